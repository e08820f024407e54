// The keyframe comparison: the map rendered offscreen at a keyframe's pose and intrinsics, at the
// image's own resolution, with an exact float depth sort and no overlays, against the keyframe image.
import { resizeIntrinsics, viewFromWorld } from './math3d.js';
import { psnrRgb, topFirstRgba8 } from './image_metrics.js';
import { setViewport } from './gl_util.js';

export class KeyframeComparer {
  /**
   * @param {WebGL2RenderingContext} gl
   * @param {import('./splat_renderer.js').SplatRenderer} splats
   * @param {import('./depth_sorter.js').DepthSorter} sorter
   */
  constructor(gl, splats, sorter, scene) {
    this.gl = gl;
    this.splats = splats;
    this.sorter = sorter;
    this.scene = scene;
    this.order = splats.createOrder();
    // Half floats keep 8-bit rounding from accumulating over thousands of blended layers.
    this.floatTarget = Boolean(gl.getExtension('EXT_color_buffer_float'));
    this.target = null;
    this.images = new Map();
  }

  keyframe(k) {
    const keyframe = this.scene.keyframes[k];
    if (!Number.isInteger(k) || !keyframe) {
      throw new Error(`no keyframe ${k}: this run has keyframes 0..${this.scene.keyframes.length - 1}`);
    }
    return keyframe;
  }

  /** The decoded keyframe image, {width, height, rgba: Uint8ClampedArray top row first}, or null. */
  image(k) {
    const { image } = this.keyframe(k);
    if (!image) return Promise.resolve(null);
    if (!this.images.has(k)) this.images.set(k, decodeImage(image));
    return this.images.get(k);
  }

  /** The offscreen render of keyframe k, {width, height, rgba: Uint8Array top row first}. */
  async render(k) {
    const { pose } = this.keyframe(k);
    const camera = this.scene.camera;
    if (!camera) throw new Error('scene.json has no camera: keyframe renders need the run\'s intrinsics');
    const image = await this.image(k);
    const intrinsics = image ? resizeIntrinsics(camera, image.width, image.height) : camera;
    const view = viewFromWorld(pose);
    const { order } = await this.sorter.sort(pose, true);
    this.order.upload(order);
    const gl = this.gl;
    this.bindTarget(intrinsics.width, intrinsics.height);
    setViewport(gl, { x: 0, y: 0, width: intrinsics.width, height: intrinsics.height }, intrinsics.height);
    this.splats.draw(this.order, { viewFromWorld: view, intrinsics }, false);
    const pixels = await readPixelsAsync(gl, intrinsics.width, intrinsics.height, this.target.float);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return { width: intrinsics.width, height: intrinsics.height, rgba: topFirstRgba8(pixels, intrinsics.width, intrinsics.height) };
  }

  /** Render, image and their RGB PSNR (null without an image). */
  async compare(k) {
    const [render, image] = await Promise.all([this.render(k), this.image(k)]);
    return { render, image, psnr: image ? psnrRgb(render.rgba, image.rgba) : null };
  }

  bindTarget(width, height) {
    const gl = this.gl;
    if (!this.target || this.target.width !== width || this.target.height !== height) {
      if (this.target) {
        gl.deleteFramebuffer(this.target.framebuffer);
        gl.deleteTexture(this.target.texture);
      }
      this.target = createTarget(gl, width, height, this.floatTarget) ?? createTarget(gl, width, height, false);
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.target.framebuffer);
  }
}

function createTarget(gl, width, height, float) {
  const texture = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, texture);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.texStorage2D(gl.TEXTURE_2D, 1, float ? gl.RGBA16F : gl.RGBA8, width, height);
  const framebuffer = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, framebuffer);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, texture, 0);
  if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE) {
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.deleteFramebuffer(framebuffer);
    gl.deleteTexture(texture);
    return null;
  }
  return { width, height, float, texture, framebuffer };
}

/**
 * Reads the bound framebuffer through a pixel buffer and a fence, so the main thread never stalls
 * on the GPU (a synchronous readPixels also makes Chrome log a performance warning).
 * @returns {Promise<Float32Array|Uint8Array>} [H, W, 4], bottom row first
 */
async function readPixelsAsync(gl, width, height, float) {
  const pixels = float ? new Float32Array(width * height * 4) : new Uint8Array(width * height * 4);
  const buffer = gl.createBuffer();
  gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buffer);
  gl.bufferData(gl.PIXEL_PACK_BUFFER, pixels.byteLength, gl.STREAM_READ);
  gl.readPixels(0, 0, width, height, gl.RGBA, float ? gl.FLOAT : gl.UNSIGNED_BYTE, 0);
  gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
  gl.flush();
  while (gl.clientWaitSync(sync, 0, 0) === gl.TIMEOUT_EXPIRED) {
    await new Promise((resolve) => setTimeout(resolve, 1));
  }
  gl.deleteSync(sync);
  gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buffer);
  gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, pixels);
  gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  gl.deleteBuffer(buffer);
  return pixels;
}

/** Fetches and decodes an image to raw RGBA (no colour management, no premultiplication). */
async function decodeImage(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`Failed to load keyframe image ${url}: HTTP ${response.status} ${response.statusText}`);
  const bitmap = await createImageBitmap(await response.blob(), { colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
  const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
  const context = canvas.getContext('2d', { willReadFrequently: true });
  context.drawImage(bitmap, 0, 0);
  bitmap.close();
  const { data } = context.getImageData(0, 0, canvas.width, canvas.height);
  return { width: canvas.width, height: canvas.height, rgba: data };
}
