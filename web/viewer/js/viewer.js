// The interactive view: owns the GL context, the camera, the sort requests and the frame loop.
// Frames are drawn on demand (a change asks for one), and promises wait for a frame that shows a
// given state, which is what the test hooks and the UI await.
import { cameraAxis, dot, intrinsicsFromFov, letterbox, sub, viewFromWorld } from './math3d.js';
import { FAR, NEAR } from './depth_sort.js';
import { DepthSorter } from './depth_sorter.js';
import { KeyframeComparer } from './keyframe_compare.js';
import { Navigation, worldUp } from './navigation.js';
import { NavigationInput } from './navigation_input.js';
import { OverlayRenderer } from './overlay_renderer.js';
import { SplatRenderer } from './splat_renderer.js';
import { robustBounds } from './scene_data.js';
import { setViewport } from './gl_util.js';

const FREE_FOV_Y = (60 * Math.PI) / 180;
const LETTERBOX_GREY = 0.12;

export class Viewer {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {(error: Error) => void} onError
   */
  constructor(canvas, scene, onError) {
    const gl = canvas.getContext('webgl2', { preserveDrawingBuffer: true, antialias: false, alpha: false });
    if (!gl) throw new Error('WebGL2 is not available in this browser: the map viewer needs it');
    this.gl = gl;
    this.canvas = canvas;
    this.scene = scene;
    this.onError = onError;
    this.bounds = robustBounds(scene.centreRadius);
    this.splats = new SplatRenderer(gl, scene);
    const frustumCamera = scene.camera ?? intrinsicsFromFov(640, 480, FREE_FOV_Y);
    this.overlays = new OverlayRenderer(gl, scene, frustumCamera, 0.03 * this.bounds.radius);
    this.sorter = new DepthSorter(positionsOf(scene.centreRadius));
    this.sorter.onerror = onError;
    this.comparer = new KeyframeComparer(gl, this.splats, this.sorter, scene);

    const firstPose = scene.keyframes[0]?.pose;
    this.navigation = new Navigation(worldUp(scene.keyframes), firstPose ? cameraAxis(firstPose, 2) : [1, 0, 0]);
    this.navigationMode = 'orbit';
    this.input = new NavigationInput(canvas, this.navigation, {
      mode: () => this.navigationMode,
      focalPixels: () => this.mainCamera().intrinsics.fy / devicePixelRatio,
      speed: () => 0.5 * this.bounds.radius,
      onMove: () => this.requestFrame(),
    });
    this.colorMode = 'rgb';
    this.visibleOverlays = new Set(this.overlays.available());
    this.keyframePose = null; // the pose shown with the run's intrinsics, until the user moves

    this.order = this.splats.createOrder();
    this.sortedVersion = -1;
    this.sortInFlight = false;
    this.sortMs = 0;
    this.sortLog = null; // sort times collected while a benchmark runs
    this.frameTimes = [];
    this.lastFrameMs = 0;
    this.lastTime = null;
    this.frameRequested = false;
    this.waiters = [];

    if (firstPose) this.navigation.setPose(firstPose, this.orbitDistance(firstPose));
    else this.resetView();
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  /** Frames the whole map in orbit view. */
  resetView() {
    this.keyframePose = null;
    this.navigation.frame(this.bounds.centre, this.bounds.radius, FREE_FOV_Y);
    this.requestFrame();
  }

  setNavigationMode(mode) {
    if (mode !== 'orbit' && mode !== 'fly') throw new Error(`unknown navigation mode "${mode}" (orbit or fly)`);
    this.navigationMode = mode;
  }

  setOverlay(name, visible) {
    if (visible) this.visibleOverlays.add(name);
    else this.visibleOverlays.delete(name);
    return this.nextFrame(() => true);
  }

  /** Resolves once a frame in `mode` ('rgb' or 'semantic') is drawn. */
  setColorMode(mode) {
    if (mode !== 'rgb' && mode !== 'semantic') return Promise.reject(new Error(`unknown colour mode "${mode}" (rgb or semantic)`));
    if (mode === 'semantic' && !this.scene.semantic) return Promise.reject(new Error('this map has no semantic colours'));
    this.colorMode = mode;
    return this.nextFrame((frame) => frame.colorMode === mode);
  }

  /** Puts the camera at keyframe k with the run's intrinsics; resolves once that view is drawn. */
  showKeyframe(k) {
    const { pose } = this.comparer.keyframe(k);
    this.keyframePose = pose;
    this.navigation.setPose(pose, this.orbitDistance(pose));
    const version = this.navigation.version;
    return this.nextFrame((frame) => frame.sortedVersion >= version);
  }

  /** Resolves on the first drawn frame with the sorted map (the page's "ready"). */
  firstFrame() {
    return this.nextFrame((frame) => frame.sortedVersion >= 0);
  }

  stats() {
    const now = performance.now();
    this.frameTimes = this.frameTimes.filter((t) => now - t <= 1000);
    return {
      gaussians: this.scene.count,
      drawn: this.order.count,
      fps: this.frameTimes.length,
      sortMs: this.sortMs,
      lastFrameMs: this.lastFrameMs,
    };
  }

  /**
   * Orbits the camera by a small step per frame for `frames` frames, as a user dragging would, and
   * returns the wall time of each frame (drawn and finished: a 1-pixel read-back waits for the GPU)
   * and the worker sorts that completed meanwhile (the worker re-sorts as the view keeps moving).
   */
  async benchmark(frames) {
    const pixel = new Uint8Array(4);
    const frameMs = [];
    this.sortLog = [];
    let last = performance.now();
    for (let i = 0; i < frames; i++) {
      this.keyframePose = null;
      this.navigation.orbit((2 * Math.PI) / 240, 0); // a full turn in 240 frames
      await this.nextFrame(() => true);
      this.gl.readPixels(0, 0, 1, 1, this.gl.RGBA, this.gl.UNSIGNED_BYTE, pixel);
      const now = performance.now();
      frameMs.push(now - last);
      last = now;
    }
    const sortMs = this.sortLog;
    this.sortLog = null;
    return { frameMs, sortMs };
  }

  /** Orbit pivot for a pose: the map centre's depth ahead of it, so orbiting stays near the map. */
  orbitDistance(pose) {
    const depth = dot(sub(this.bounds.centre, pose.translation), cameraAxis(pose, 2));
    return Math.max(0.1 * this.bounds.radius, depth);
  }

  /** The main view's camera: the run's intrinsics letterboxed at a keyframe, else a 60° pinhole. */
  mainCamera() {
    const { width, height } = this.canvas;
    const pose = this.navigation.pose();
    const view = viewFromWorld(pose);
    if (this.keyframePose && pose === this.keyframePose && this.scene.camera) {
      return { viewFromWorld: view, ...letterbox(this.scene.camera, width, height) };
    }
    return { viewFromWorld: view, intrinsics: intrinsicsFromFov(width, height, FREE_FOV_Y), viewport: { x: 0, y: 0, width, height } };
  }

  resize() {
    const width = Math.max(1, Math.round(this.canvas.clientWidth * devicePixelRatio));
    const height = Math.max(1, Math.round(this.canvas.clientHeight * devicePixelRatio));
    if (width !== this.canvas.width || height !== this.canvas.height) {
      this.canvas.width = width;
      this.canvas.height = height;
    }
    this.requestFrame();
  }

  nextFrame(predicate) {
    return new Promise((resolve) => {
      this.waiters.push({ predicate, resolve });
      this.requestFrame();
    });
  }

  requestFrame() {
    if (this.frameRequested) return;
    this.frameRequested = true;
    requestAnimationFrame((time) => this.frame(time));
  }

  /** Re-sorts when the view moved since the last sort; one request in flight at a time. */
  requestSort() {
    const version = this.navigation.version;
    if (this.sortInFlight || this.sortedVersion === version) return;
    this.sortInFlight = true;
    this.sorter.sort(this.navigation.pose(), false).then(({ order, sortMs }) => {
      this.order.upload(order);
      this.sortedVersion = version;
      this.sortMs = sortMs;
      this.sortLog?.push(sortMs);
      this.sortInFlight = false;
      this.requestFrame();
    }, this.onError);
  }

  frame(time) {
    this.frameRequested = false;
    const seconds = this.lastTime === null ? 0 : Math.min(0.1, (time - this.lastTime) / 1000);
    this.lastTime = time;
    if (this.input.update(seconds)) this.requestFrame();
    this.requestSort();
    if (this.sortedVersion < 0) return; // nothing to draw until the first order arrives

    const start = performance.now();
    const gl = this.gl;
    const camera = this.mainCamera();
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.disable(gl.SCISSOR_TEST);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(LETTERBOX_GREY, LETTERBOX_GREY, LETTERBOX_GREY, 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
    setViewport(gl, camera.viewport, this.canvas.height);
    this.splats.draw(this.order, camera, this.colorMode === 'semantic');
    this.overlays.draw(camera, this.visibleOverlays, NEAR, FAR);
    gl.disable(gl.SCISSOR_TEST);
    this.lastFrameMs = performance.now() - start;
    this.frameTimes.push(start);

    const drawn = { colorMode: this.colorMode, sortedVersion: this.sortedVersion };
    this.waiters = this.waiters.filter(({ predicate, resolve }) => {
      if (!predicate(drawn)) return true;
      resolve();
      return false;
    });
    this.onFrame?.(this.stats());
  }
}

/** The centres alone, [N, 3], in a buffer of their own (it is transferred to the sort worker). */
function positionsOf(centreRadius) {
  const count = centreRadius.length / 4;
  const positions = new Float32Array(3 * count);
  for (let i = 0; i < count; i++) {
    positions[3 * i] = centreRadius[4 * i];
    positions[3 * i + 1] = centreRadius[4 * i + 1];
    positions[3 * i + 2] = centreRadius[4 * i + 2];
  }
  return positions;
}
