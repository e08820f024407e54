import assert from 'node:assert/strict';
import test from 'node:test';
import { parseFixedSize, parseSceneJson, parseSplat, robustBounds } from '../js/scene_data.js';

function splatOf(gaussians) {
  const buffer = new ArrayBuffer(32 * gaussians.length);
  const view = new DataView(buffer);
  gaussians.forEach(({ p, r, rgba }, i) => {
    p.forEach((v, a) => view.setFloat32(32 * i + 4 * a, v, true));
    for (let a = 0; a < 3; a++) view.setFloat32(32 * i + 12 + 4 * a, r, true);
    rgba.forEach((v, c) => view.setUint8(32 * i + 24 + c, v));
    [255, 128, 128, 128].forEach((v, c) => view.setUint8(32 * i + 28 + c, v));
  });
  return buffer;
}

test('parseSplat reads centre, radius, colour and opacity', () => {
  const { centreRadius, colour } = parseSplat(splatOf([
    { p: [1, 2, 3], r: 0.5, rgba: [10, 20, 30, 40] },
    { p: [-1, 0, 0.25], r: 0.01, rgba: [1, 2, 3, 255] },
  ]), 2);
  assert.deepEqual([...centreRadius], [1, 2, 3, 0.5, -1, 0, 0.25, Math.fround(0.01)]);
  assert.deepEqual([...colour], [10, 20, 30, 40, 1, 2, 3, 255]);
});

test('wrong sizes are reported with the expected size', () => {
  assert.throws(() => parseSplat(new ArrayBuffer(33), 1), /gaussians.splat is 33 bytes, expected 32 x 1 Gaussians = 32/);
  assert.throws(() => parseFixedSize(new ArrayBuffer(8), 3, 4, Uint8Array, 'semantic.rgba'), /semantic.rgba is 8 bytes, expected 4 x 3 = 12/);
});

test('parseSceneJson checks the format and turns poses into matrices', () => {
  assert.throws(() => parseSceneJson({ format: 'other' }), /format/);
  const scene = parseSceneJson({
    format: 'rgbds-viewer', version: 1,
    gaussians: { count: 2, background: [255, 255, 255] },
    trajectory: { estimated: [[0, 1, 2, 3, 0, 0, 0, 1]], ground_truth: null },
    keyframes: [{ timestamp: 0, frame: 0, pose: [1, 2, 3, 0, 0, 0, 1], image: null }],
  });
  assert.deepEqual(scene.background, [1, 1, 1]);
  assert.equal(scene.groundTruth, null);
  assert.deepEqual(scene.estimated[0].translation, [1, 2, 3]);
  assert.deepEqual(scene.keyframes[0].pose.rotation, [1, 0, 0, 0, 1, 0, 0, 0, 1]);
  assert.equal(scene.keyframes[0].image, null);
});

test('robustBounds ignores a few far-away Gaussians', () => {
  const count = 1000;
  const centreRadius = new Float32Array(4 * count);
  for (let i = 0; i < count; i++) centreRadius.set([(i % 10) / 9 * 2 - 1, 0, 0, 0.01], 4 * i);
  centreRadius.set([1000, 0, 0, 0.01], 0);
  const { centre, radius } = robustBounds(centreRadius);
  assert.ok(Math.abs(centre[0]) < 0.01 && radius > 0.9 && radius < 1.1, `${centre} ${radius}`);
});
