import assert from 'node:assert/strict';
import test from 'node:test';
import { Navigation, worldUp } from '../js/navigation.js';
import { cameraAxis, dot, norm, poseFromTum, sub } from '../js/math3d.js';

const near = (a, b, tolerance = 1e-9) => assert.ok(norm(sub(a, b)) < tolerance, `${a} != ${b}`);

test('the pose is a right-handed OpenCV frame with -y up', () => {
  const navigation = new Navigation([0, 0, 1]);
  navigation.orbit(0.7, -0.3);
  const pose = navigation.pose();
  const [x, y, z] = [0, 1, 2].map((i) => cameraAxis(pose, i));
  assert.ok(Math.abs(dot(x, y)) < 1e-12 && Math.abs(dot(y, z)) < 1e-12 && Math.abs(norm(x) - 1) < 1e-12);
  assert.ok(Math.abs(dot(x, [0, 0, 1])) < 1e-12, 'no roll');
  assert.ok(dot(y, [0, 0, 1]) < 0, 'y points down');
  near(z, navigation.forward());
});

test('setPose shows the pose exactly until the user moves', () => {
  const navigation = new Navigation([0, -1, 0]);
  const pose = poseFromTum([0.1, 0.2, 0.3, 0.05, 0.1, 0.02, 0.99]);
  navigation.setPose(pose, 2);
  assert.equal(navigation.pose(), pose);
  near(navigation.eye(), pose.translation, 1e-9);
  navigation.orbit(0.1, 0);
  assert.notEqual(navigation.pose(), pose);
});

test('orbit keeps the target, look keeps the eye', () => {
  const navigation = new Navigation([0, 0, 1]);
  navigation.frame([1, 2, 3], 2, Math.PI / 3);
  const target = [...navigation.target];
  navigation.orbit(0.5, 0.2);
  near(navigation.target, target);
  assert.ok(Math.abs(norm(sub(navigation.eye(), target)) - navigation.distance) < 1e-9);
  const eye = navigation.eye();
  navigation.look(-0.3, 0.1);
  near(navigation.eye(), eye, 1e-9);
});

test('pitch stops short of the poles', () => {
  const navigation = new Navigation([0, 0, 1]);
  navigation.orbit(0, 10);
  assert.ok(navigation.pitch < Math.PI / 2);
});

test('fly moves along the view and world up; versions count changes', () => {
  const navigation = new Navigation([0, 0, 1]);
  const before = navigation.eye();
  const version = navigation.version;
  navigation.move(1, 0, 2);
  near(sub(navigation.eye(), before), [navigation.forward()[0], navigation.forward()[1], navigation.forward()[2] + 2]);
  assert.equal(navigation.version, version + 1);
});

test('world up is the mean of the keyframes\' -y axes', () => {
  const upright = { pose: poseFromTum([0, 0, 0, 0, 0, 0, 1]) };
  near(worldUp([upright, upright]), [0, -1, 0]);
  near(worldUp([]), [0, -1, 0]);
});
