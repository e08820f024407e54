import assert from 'node:assert/strict';
import test from 'node:test';
import { FAR, NEAR, sortBackToFrontExact, sortBackToFrontQuantised, viewDepths } from '../js/depth_sort.js';

function randomDepths(n, seed = 1) {
  let state = seed;
  const random = () => ((state = (state * 1664525 + 1013904223) >>> 0) / 2 ** 32);
  return Float32Array.from({ length: n }, () => random() * 20 - 2); // some behind the camera
}

const visibleIndices = (depths) => [...depths.keys()].filter((i) => depths[i] > NEAR && depths[i] < FAR);

test('viewDepths applies the z row', () => {
  const depths = new Float32Array(2);
  viewDepths(new Float32Array([1, 2, 3, -1, 0, 4]), [0.5, 0, 1, 2], depths);
  assert.deepEqual([...depths], [5.5, 5.5]);
});

test('the exact sort is farthest first, drops the invisible and is stable', () => {
  const depths = randomDepths(5000);
  depths[10] = depths[20] = 3.25; // ties: decreasing index (the CPU's front-to-back ties reversed)
  depths[30] = FAR;
  depths[31] = NEAR;
  const expected = visibleIndices(depths).sort((a, b) => depths[b] - depths[a] || b - a);
  assert.deepEqual([...sortBackToFrontExact(depths)], expected);
});

test('the quantised sort is farthest first within its 16-bit resolution', () => {
  const depths = randomDepths(20000, 7);
  const order = sortBackToFrontQuantised(depths);
  const visible = visibleIndices(depths);
  assert.equal(order.length, visible.length);
  assert.deepEqual([...order].sort((a, b) => a - b), visible);
  const range = Math.max(...visible.map((i) => depths[i])) - Math.min(...visible.map((i) => depths[i]));
  for (let j = 1; j < order.length; j++) {
    assert.ok(depths[order[j]] <= depths[order[j - 1]] + range / 65535, `order breaks at ${j}`);
  }
});

test('the quantised sort copes with one depth and with nothing visible', () => {
  assert.deepEqual([...sortBackToFrontQuantised(new Float32Array([2, 2, 2]))], [2, 1, 0]);
  assert.equal(sortBackToFrontQuantised(new Float32Array([-1, 0, 200])).length, 0);
  assert.equal(sortBackToFrontExact(new Float32Array([-1, 0, 200])).length, 0);
});
