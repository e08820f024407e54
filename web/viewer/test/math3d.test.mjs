import assert from 'node:assert/strict';
import test from 'node:test';
import {
  clipFromCamera, intrinsicsFromFov, letterbox, multiply, poseFromTum, resizeIntrinsics, rotationFromQuaternion,
  viewFromWorld, worldFromCamera,
} from '../js/math3d.js';

const close = (actual, expected, tolerance = 1e-5) =>
  expected.forEach((e, i) => assert.ok(Math.abs(actual[i] - e) <= tolerance, `[${i}] ${actual[i]} != ${e}`));

const transform = (m, [x, y, z]) => [0, 1, 2, 3].map((r) => m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r]);

test('a quaternion of 90 degrees about z turns x into y', () => {
  const s = Math.SQRT1_2;
  const r = rotationFromQuaternion(0, 0, s, s);
  close([r[0], r[3], r[6]], [0, 1, 0]);
});

test('viewFromWorld inverts the pose', () => {
  const pose = poseFromTum([1, 2, 3, 0.1, -0.2, 0.3, 0.9]);
  const pCam = [0.4, -0.5, 2];
  const pWorld = worldFromCamera(pose, pCam);
  close(transform(viewFromWorld(pose), pWorld).slice(0, 3), pCam);
});

test('clipFromCamera lands a point on its pixel centre, rows from the top', () => {
  const camera = { width: 320, height: 240, fx: 160, fy: 150, cx: 159.5, cy: 119.5 };
  const [x, y, z] = [0.3, -0.2, 2];
  const [u, v] = [160 * x / z + 159.5, 150 * y / z + 119.5];
  const clip = transform(clipFromCamera(camera, 0.01, 100), [x, y, z]);
  const windowX = ((clip[0] / clip[3] + 1) / 2) * camera.width;
  const windowY = ((clip[1] / clip[3] + 1) / 2) * camera.height; // from the bottom
  close([windowX, windowY], [u + 0.5, camera.height - v - 0.5], 1e-3);
  assert.ok(Math.abs(transform(clipFromCamera(camera, 0.01, 100), [0, 0, 0.01])[2] / 0.01 + 1) < 1e-4, 'near maps to -1');
});

test('multiply composes like applying right to left', () => {
  const pose = poseFromTum([0.5, 0, -1, 0, 0.3, 0, 0.95]);
  const camera = intrinsicsFromFov(640, 480, Math.PI / 3);
  const p = [0.2, 0.1, 0.7];
  const direct = transform(clipFromCamera(camera, 0.1, 10), transform(viewFromWorld(pose), p).slice(0, 3));
  close(transform(multiply(clipFromCamera(camera, 0.1, 10), viewFromWorld(pose)), p), direct, 1e-4);
});

test('intrinsicsFromFov gives the vertical field of view', () => {
  const { fy, cx, cy } = intrinsicsFromFov(800, 600, Math.PI / 3);
  assert.ok(Math.abs(2 * Math.atan(300 / fy) - Math.PI / 3) < 1e-9);
  assert.deepEqual([cx, cy], [399.5, 299.5]);
});

test('resizeIntrinsics scales about the image corner', () => {
  const r = resizeIntrinsics({ width: 320, height: 240, fx: 160, fy: 160, cx: 159.5, cy: 119.5 }, 640, 480);
  assert.deepEqual(r, { width: 640, height: 480, fx: 320, fy: 320, cx: 319.5, cy: 239.5 });
});

test('letterbox keeps the aspect and centres the viewport', () => {
  const camera = { width: 320, height: 240, fx: 160, fy: 160, cx: 159.5, cy: 119.5 };
  const { intrinsics, viewport } = letterbox(camera, 1000, 600);
  assert.deepEqual(viewport, { x: 100, y: 0, width: 800, height: 600 });
  assert.equal(intrinsics.fx, 400);
  assert.equal(intrinsics.cy, 299.5);
});
