// Small 3D maths for poses and pinhole cameras.
//
// Conventions (CONTRACT.md): a pose is T_world_cam, `rotation` a row-major 3x3 array (columns are the
// camera axes in world coordinates) and `translation` the camera centre in world coordinates. The
// camera frame is OpenCV's: x right, y down, z forward. 4x4 matrices handed to WebGL are column-major
// Float32Arrays.

export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const norm = (a) => Math.sqrt(dot(a, a));
export const normalize = (a) => scale(a, 1 / (norm(a) || 1));

/** Row-major rotation matrix of the unit quaternion (qx, qy, qz, qw); renormalised first. */
export function rotationFromQuaternion(qx, qy, qz, qw) {
  const n = Math.hypot(qx, qy, qz, qw) || 1;
  const [x, y, z, w] = [qx / n, qy / n, qz / n, qw / n];
  return [
    1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
    2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
    2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
  ];
}

/** Pose from a TUM tail [tx, ty, tz, qx, qy, qz, qw]. */
export function poseFromTum([tx, ty, tz, qx, qy, qz, qw]) {
  return { rotation: rotationFromQuaternion(qx, qy, qz, qw), translation: [tx, ty, tz] };
}

/** Pose whose camera axes are the given world vectors (x right, y down, z forward) at `centre`. */
export function poseFromAxes(x, y, z, centre) {
  return { rotation: [x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]], translation: [...centre] };
}

/** Camera axis `i` (0 x, 1 y, 2 z) of a pose, in world coordinates. */
export const cameraAxis = (pose, i) => [pose.rotation[i], pose.rotation[3 + i], pose.rotation[6 + i]];

/** p_world = R p_cam + t. */
export function worldFromCamera(pose, p) {
  const r = pose.rotation;
  return [
    r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + pose.translation[0],
    r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + pose.translation[1],
    r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + pose.translation[2],
  ];
}

/** Column-major 4x4 of p_cam = R^T (p_world - t). */
export function viewFromWorld(pose) {
  const r = pose.rotation;
  const t = pose.translation;
  const m = new Float32Array(16);
  for (let row = 0; row < 3; row++) {
    // Row `row` of R^T is column `row` of R.
    const axis = [r[row], r[3 + row], r[6 + row]];
    m[row] = axis[0];
    m[4 + row] = axis[1];
    m[8 + row] = axis[2];
    m[12 + row] = -dot(axis, t);
  }
  m[15] = 1;
  return m;
}

/**
 * Column-major clip-from-camera matrix of a pinhole camera, so that the GPU's viewport transform
 * lands a camera point exactly on pixel (fx x / z + cx, fy y / z + cy), pixel centres at integers
 * and rows counted from the top (the rasteriser's convention), with depth mapped from [near, far].
 */
export function clipFromCamera({ width, height, fx, fy, cx, cy }, near, far) {
  const m = new Float32Array(16);
  m[0] = (2 * fx) / width;
  m[8] = (2 * (cx + 0.5)) / width - 1;
  m[5] = (-2 * fy) / height;
  m[9] = 1 - (2 * (cy + 0.5)) / height;
  m[10] = (far + near) / (far - near);
  m[14] = (-2 * far * near) / (far - near);
  m[11] = 1;
  return m;
}

/** Column-major a * b. */
export function multiply(a, b) {
  const m = new Float32Array(16);
  for (let col = 0; col < 4; col++) {
    for (let row = 0; row < 4; row++) {
      let sum = 0;
      for (let k = 0; k < 4; k++) sum += a[k * 4 + row] * b[col * 4 + k];
      m[col * 4 + row] = sum;
    }
  }
  return m;
}

/** Pinhole camera of a `width` x `height` view with the given vertical field of view. */
export function intrinsicsFromFov(width, height, fovYRadians) {
  const f = height / 2 / Math.tan(fovYRadians / 2);
  return { width, height, fx: f, fy: f, cx: (width - 1) / 2, cy: (height - 1) / 2 };
}

/**
 * Intrinsics resampled to a `width` x `height` image of the same field of view. Pixel centres sit
 * at integers, so the principal point scales about the image corner at (-0.5, -0.5).
 */
export function resizeIntrinsics(camera, width, height) {
  const sx = width / camera.width;
  const sy = height / camera.height;
  return {
    width, height,
    fx: camera.fx * sx, fy: camera.fy * sy,
    cx: (camera.cx + 0.5) * sx - 0.5, cy: (camera.cy + 0.5) * sy - 0.5,
  };
}

/**
 * Letterboxes `camera` into a canvas: the largest viewport of the camera's aspect, centred, and the
 * intrinsics scaled to it.
 */
export function letterbox(camera, canvasWidth, canvasHeight) {
  const s = Math.min(canvasWidth / camera.width, canvasHeight / camera.height);
  const width = Math.max(1, Math.round(camera.width * s));
  const height = Math.max(1, Math.round(camera.height * s));
  return {
    intrinsics: resizeIntrinsics(camera, width, height),
    viewport: { x: Math.floor((canvasWidth - width) / 2), y: Math.floor((canvasHeight - height) / 2), width, height },
  };
}
