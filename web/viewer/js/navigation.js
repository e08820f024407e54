// The interactive camera's pose: a target, a distance and yaw/pitch about the world's "up". Orbit
// turns the camera about the target, fly turns it about its own centre; both share this state so
// switching modes never moves the view. Pure (no DOM): the input bindings live in navigation_input.js.
import { add, cameraAxis, cross, dot, normalize, poseFromAxes, scale, sub } from './math3d.js';

const MAX_PITCH = (89 * Math.PI) / 180;

export class Navigation {
  /**
   * @param {number[]} up world up (unit)
   * @param {number[]} forwardHint a horizontal-ish direction that becomes yaw 0
   */
  constructor(up, forwardHint = [1, 0, 0]) {
    this.up = normalize(up);
    let e1 = sub(forwardHint, scale(this.up, dot(forwardHint, this.up)));
    if (Math.hypot(...e1) < 1e-6) e1 = Math.abs(this.up[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
    this.e1 = normalize(sub(e1, scale(this.up, dot(e1, this.up))));
    this.e2 = cross(this.up, this.e1);
    this.target = [0, 0, 0];
    this.distance = 1;
    this.yaw = 0;
    this.pitch = 0;
    // An exact pose (with roll) shown until the user moves: keyframe views are not yaw/pitch.
    this.pinned = null;
    // Bumped on every change; the viewer compares it to know when to re-sort and redraw.
    this.version = 0;
  }

  forward() {
    const c = Math.cos(this.pitch);
    return add(add(scale(this.e1, c * Math.cos(this.yaw)), scale(this.e2, c * Math.sin(this.yaw))), scale(this.up, Math.sin(this.pitch)));
  }

  eye() {
    return sub(this.target, scale(this.forward(), this.distance));
  }

  /** T_world_cam of the current view. */
  pose() {
    if (this.pinned) return this.pinned;
    const z = this.forward();
    const x = normalize(cross(z, this.up));
    return poseFromAxes(x, cross(z, x), z, this.eye());
  }

  /** Shows `pose` exactly; orbiting then turns about the point `distance` ahead of it. */
  setPose(pose, distance = this.distance) {
    const z = cameraAxis(pose, 2);
    this.pitch = Math.asin(Math.max(-1, Math.min(1, dot(z, this.up))));
    this.pitch = Math.max(-MAX_PITCH, Math.min(MAX_PITCH, this.pitch));
    this.yaw = Math.atan2(dot(z, this.e2), dot(z, this.e1));
    this.distance = distance;
    this.target = add(pose.translation, scale(z, distance));
    this.pinned = pose;
    this.version++;
  }

  /** Looks at `centre` from far enough for a sphere of `radius` to fit a `fovY` view. */
  frame(centre, radius, fovY) {
    this.target = [...centre];
    this.distance = radius / Math.sin(fovY / 2);
    this.pitch = -0.35;
    this.changed();
  }

  /** Orbit: turns the camera about the target. */
  orbit(dYaw, dPitch) {
    this.turn(dYaw, dPitch);
    this.changed();
  }

  /** Fly: turns the camera about its centre. */
  look(dYaw, dPitch) {
    const eye = this.eye();
    this.turn(dYaw, dPitch);
    this.target = add(eye, scale(this.forward(), this.distance));
    this.changed();
  }

  /** Moves target and camera along the camera's x and y by fractions of the distance. */
  pan(dx, dy) {
    const { rotation } = this.pose();
    const x = [rotation[0], rotation[3], rotation[6]];
    const y = [rotation[1], rotation[4], rotation[7]];
    this.target = sub(this.target, scale(add(scale(x, dx), scale(y, dy)), this.distance));
    this.changed();
  }

  /** Orbit zoom: scales the distance to the target. */
  zoom(factor) {
    this.distance = Math.max(1e-3, this.distance * factor);
    this.changed();
  }

  /** Fly: translates along the view direction, the camera's right and world up. */
  move(forward, right, up) {
    const z = this.forward();
    const x = normalize(cross(z, this.up));
    this.target = add(this.target, add(add(scale(z, forward), scale(x, right)), scale(this.up, up)));
    this.changed();
  }

  turn(dYaw, dPitch) {
    this.yaw += dYaw;
    this.pitch = Math.max(-MAX_PITCH, Math.min(MAX_PITCH, this.pitch + dPitch));
  }

  changed() {
    this.pinned = null;
    this.version++;
  }
}

/** World up: the mean of the keyframes' -y axes (cameras are mostly held upright); else -y. */
export function worldUp(keyframes) {
  const sum = keyframes.reduce((acc, { pose }) => sub(acc, cameraAxis(pose, 1)), [0, 0, 0]);
  return Math.hypot(...sum) > 1e-6 ? normalize(sum) : [0, -1, 0];
}
