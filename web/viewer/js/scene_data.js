// Loads one run's site files (CONTRACT.md) into typed arrays; the parsers are pure and checked.
import { poseFromTum } from './math3d.js';

const SPLAT_BYTES = 32;

/**
 * Centres, radii and colours of an antimatter15 .splat buffer.
 * @returns {{centreRadius: Float32Array, colour: Uint8Array}} [N, 4] x y z radius; [N, 4] r g b opacity
 */
export function parseSplat(buffer, count, name = 'gaussians.splat') {
  if (buffer.byteLength !== count * SPLAT_BYTES) {
    throw new Error(`${name} is ${buffer.byteLength} bytes, expected ${SPLAT_BYTES} x ${count} Gaussians = ${count * SPLAT_BYTES}`);
  }
  const view = new DataView(buffer);
  const bytes = new Uint8Array(buffer);
  const centreRadius = new Float32Array(4 * count);
  const colour = new Uint8Array(4 * count);
  for (let i = 0; i < count; i++) {
    const at = i * SPLAT_BYTES;
    centreRadius[4 * i] = view.getFloat32(at, true);
    centreRadius[4 * i + 1] = view.getFloat32(at + 4, true);
    centreRadius[4 * i + 2] = view.getFloat32(at + 8, true);
    centreRadius[4 * i + 3] = view.getFloat32(at + 12, true); // sx = sy = sz: the map is isotropic
    colour.set(bytes.subarray(at + 24, at + 28), 4 * i);
  }
  return { centreRadius, colour };
}

/** Checks a per-element buffer's size and returns it as the given typed array. */
export function parseFixedSize(buffer, count, bytesPerElement, Type, name) {
  if (buffer.byteLength !== count * bytesPerElement) {
    throw new Error(`${name} is ${buffer.byteLength} bytes, expected ${bytesPerElement} x ${count} = ${count * bytesPerElement}`);
  }
  return new Type(buffer);
}

/** Background as 0..1 floats (scene.json may give 0..255 integers). */
function normaliseBackground(background) {
  const rgb = Array.isArray(background) && background.length === 3 ? background : [0, 0, 0];
  return rgb.some((v) => v > 1) ? rgb.map((v) => v / 255) : rgb;
}

/** The scene.json fields the page uses, checked; poses turned into {rotation, translation}. */
export function parseSceneJson(json) {
  if (json.format !== 'rgbds-viewer') throw new Error(`scene.json: format is "${json.format}", expected "rgbds-viewer"`);
  if (json.version !== 1) throw new Error(`scene.json: version ${json.version} is not supported (this page reads version 1)`);
  const count = json.gaussians?.count;
  if (!Number.isInteger(count) || count < 0) throw new Error('scene.json: gaussians.count is missing');
  return {
    title: json.title ?? '',
    run: json.run ?? {},
    camera: json.camera ?? null,
    metrics: json.metrics ?? {},
    classes: json.classes ?? [],
    count,
    background: normaliseBackground(json.gaussians.background),
    estimated: (json.trajectory?.estimated ?? []).map((row) => poseFromTum(row.slice(1))),
    groundTruth: json.trajectory?.ground_truth ? json.trajectory.ground_truth.map((row) => poseFromTum(row.slice(1))) : null,
    keyframes: (json.keyframes ?? []).map((k) => ({ ...k, pose: poseFromTum(k.pose) })),
  };
}

async function fetchOk(url, what) {
  let response;
  try {
    response = await fetch(url);
  } catch (error) {
    throw new Error(`Failed to load ${what}: ${error.message}`);
  }
  if (!response.ok) throw new Error(`Failed to load ${what}: HTTP ${response.status} ${response.statusText}`);
  return response;
}

/** Fetches scene.json and its bulk files (relative to the page). */
export async function loadScene(base = '.') {
  const json = await (await fetchOk(`${base}/scene.json`, 'scene.json')).json();
  const scene = parseSceneJson(json);
  const binary = (file) => fetchOk(`${base}/${file}`, file).then((r) => r.arrayBuffer());
  const semanticFile = json.gaussians.semantic;
  const pointsFile = json.points?.file;
  const [splat, semantic, points] = await Promise.all([
    binary(json.gaussians.splat ?? 'gaussians.splat'),
    semanticFile ? binary(semanticFile) : null,
    pointsFile ? binary(pointsFile) : null,
  ]);
  Object.assign(scene, parseSplat(splat, scene.count, json.gaussians.splat));
  scene.semantic = semantic && parseFixedSize(semantic, scene.count, 4, Uint8Array, semanticFile);
  scene.points = points && parseFixedSize(points, json.points.count, 12, Float32Array, pointsFile);
  return scene;
}

/**
 * Centre and radius of the bulk of the map: per-axis 2nd..98th percentiles of (a sample of) the
 * centres, so a few stray Gaussians far away don't shrink the framed view to a dot.
 * @param {Float32Array} centreRadius [N, 4]
 */
export function robustBounds(centreRadius, maxSamples = 65536) {
  const count = centreRadius.length / 4;
  if (count === 0) return { centre: [0, 0, 0], radius: 1 };
  const stride = Math.max(1, Math.floor(count / maxSamples));
  const axes = [[], [], []];
  for (let i = 0; i < count; i += stride) {
    for (let a = 0; a < 3; a++) axes[a].push(centreRadius[4 * i + a]);
  }
  const low = [];
  const high = [];
  for (const values of axes) {
    values.sort((x, y) => x - y);
    low.push(values[Math.floor(0.02 * (values.length - 1))]);
    high.push(values[Math.ceil(0.98 * (values.length - 1))]);
  }
  const centre = low.map((v, a) => (v + high[a]) / 2);
  const radius = Math.max(1e-3, Math.hypot(...high.map((v, a) => v - low[a])) / 2);
  return { centre, radius };
}
