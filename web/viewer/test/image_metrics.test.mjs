import assert from 'node:assert/strict';
import test from 'node:test';
import { psnrRgb, toBase64, topFirstRgba8 } from '../js/image_metrics.js';

test('PSNR uses RGB only, MAX 255, over all pixels', () => {
  const a = new Uint8Array([10, 20, 30, 255, 0, 0, 0, 255]);
  const b = new Uint8Array([13, 20, 30, 0, 0, 0, 0, 7]); // alpha ignored; MSE = 9 / 6
  assert.ok(Math.abs(psnrRgb(a, b) - 10 * Math.log10((255 * 255) / 1.5)) < 1e-12);
  assert.equal(psnrRgb(a, a), Infinity);
  assert.throws(() => psnrRgb(a, new Uint8Array(4)), /different sizes/);
});

test('read-backs are flipped to top row first and floats rounded', () => {
  const bottomFirst = new Float32Array([0, 0.5, 1, 1, /* top row: */ 0.2, -1, 2, 1]);
  assert.deepEqual([...topFirstRgba8(bottomFirst, 1, 2)], [51, 0, 255, 255, 0, 128, 255, 255]);
  assert.deepEqual([...topFirstRgba8(new Uint8Array([1, 2, 3, 4, 5, 6, 7, 8]), 1, 2)], [5, 6, 7, 8, 1, 2, 3, 4]);
});

test('base64 matches Node\'s', () => {
  const bytes = Uint8Array.from({ length: 100000 }, (_, i) => (i * 37) & 255);
  assert.equal(toBase64(bytes), Buffer.from(bytes).toString('base64'));
});
