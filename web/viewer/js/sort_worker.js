// Module worker: depth-sorts the Gaussians off the main thread.
//
// Messages in:  {positions: Float32Array [N, 3]} once, then {id, zRow: [4], exact: bool}.
// Messages out: {id, order: Uint32Array (transferred), sortMs}.
import { sortBackToFrontExact, sortBackToFrontQuantised, viewDepths } from './depth_sort.js';

let positions = null;
let depths = null;

self.onmessage = ({ data }) => {
  if (data.positions) {
    positions = data.positions;
    depths = new Float32Array(positions.length / 3);
    return;
  }
  const start = performance.now();
  viewDepths(positions, data.zRow, depths);
  const order = data.exact ? sortBackToFrontExact(depths) : sortBackToFrontQuantised(depths);
  self.postMessage({ id: data.id, order, sortMs: performance.now() - start }, [order.buffer]);
};
