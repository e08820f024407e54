// Main-thread side of the sort worker: one promise per request.
import { cameraAxis, dot } from './math3d.js';

export class DepthSorter {
  /** @param {Float32Array} positions [N, 3]; transferred to the worker (unusable here afterwards) */
  constructor(positions) {
    this.worker = new Worker(new URL('./sort_worker.js', import.meta.url), { type: 'module' });
    this.pending = new Map();
    this.nextId = 0;
    this.worker.onmessage = ({ data }) => {
      const { resolve } = this.pending.get(data.id);
      this.pending.delete(data.id);
      resolve({ order: data.order, sortMs: data.sortMs });
    };
    this.worker.onerror = (event) => {
      const error = new Error(`sort worker failed: ${event.message || 'could not start js/sort_worker.js'}`);
      for (const { reject } of this.pending.values()) reject(error);
      this.pending.clear();
      this.onerror?.(error);
    };
    this.worker.postMessage({ positions }, [positions.buffer]);
  }

  /**
   * Back-to-front order of the Gaussians in front of a camera at `pose` (T_world_cam).
   * @param {boolean} exact float-exact order (keyframe renders) instead of the fast quantised one
   * @returns {Promise<{order: Uint32Array, sortMs: number}>}
   */
  sort(pose, exact) {
    // z = axis_z . (p - t), the row kept in double precision so near-equal depths order as the
    // CPU rasteriser orders them.
    const axis = cameraAxis(pose, 2);
    const zRow = [...axis, -dot(axis, pose.translation)];
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject });
      this.worker.postMessage({ id, zRow, exact });
    });
  }
}
