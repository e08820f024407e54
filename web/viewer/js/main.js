// Page entry: loads the run, wires the controls and exposes window.rgbdsViewer (the test hooks).
//
// URL query (for links and screenshots): ?mode=semantic&keyframe=3&nav=fly
import { KeyframePanel, formatStats, renderHeader, renderLegend } from './ui.js';
import { OVERLAYS } from './overlay_renderer.js';
import { Viewer } from './viewer.js';
import { loadScene } from './scene_data.js';
import { toBase64 } from './image_metrics.js';

const $ = (id) => document.getElementById(id);

function showError(error) {
  const message = error instanceof Error ? error.message : String(error);
  const box = $('error');
  box.textContent = box.hidden ? message : `${box.textContent}\n${message}`;
  box.hidden = false;
  console.error(message);
}

const asPixels = ({ width, height, rgba }) => ({ width, height, rgba: toBase64(rgba) });

function wireControls(viewer, goToKeyframe) {
  const { scene } = viewer;
  const colorButton = $('color-mode');
  colorButton.disabled = !scene.semantic;
  colorButton.addEventListener('click', () => {
    setColorMode(viewer, viewer.colorMode === 'rgb' ? 'semantic' : 'rgb').catch(showError);
  });
  $('nav-mode').addEventListener('change', (event) => viewer.setNavigationMode(event.target.value));
  $('reset-view').addEventListener('click', () => viewer.resetView());

  const overlayList = $('overlays');
  for (const name of viewer.overlays.available()) {
    const label = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.checked = viewer.visibleOverlays.has(name);
    box.id = `overlay-${name}`;
    box.addEventListener('change', () => viewer.setOverlay(name, box.checked));
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = `rgb(${OVERLAYS[name].colour.slice(0, 3).map((c) => Math.round(c * 255)).join(',')})`;
    label.append(box, swatch, OVERLAYS[name].label);
    overlayList.append(label);
  }

  const input = $('goto-keyframe-input');
  const last = scene.keyframes.length - 1;
  input.max = String(Math.max(0, last));
  $('keyframe-count').textContent = `of 0..${last}`;
  const go = (k) => {
    if (last < 0) return;
    const clamped = Math.min(last, Math.max(0, k));
    input.value = String(clamped);
    goToKeyframe(clamped).catch(showError);
  };
  $('goto-keyframe-button').addEventListener('click', () => go(Number(input.value)));
  input.addEventListener('keydown', (event) => { if (event.key === 'Enter') go(Number(input.value)); });
  $('prev-keyframe').addEventListener('click', () => go(Number(input.value) - 1));
  $('next-keyframe').addEventListener('click', () => go(Number(input.value) + 1));
  for (const id of ['goto-keyframe-button', 'prev-keyframe', 'next-keyframe', 'goto-keyframe-input']) $(id).disabled = last < 0;
}

/** Switches the colour mode and reflects it in the button and the legend. */
function setColorMode(viewer, mode) {
  const drawn = viewer.setColorMode(mode);
  const semantic = viewer.colorMode === 'semantic';
  $('color-mode').textContent = semantic ? 'Show RGB' : 'Show semantic';
  $('color-mode').setAttribute('aria-pressed', String(semantic));
  $('legend').hidden = !semantic || viewer.scene.classes.length === 0;
  return drawn;
}

async function start() {
  const scene = await loadScene('.');
  renderHeader(document, scene);
  renderLegend($('legend'), scene.classes);
  const viewer = new Viewer($('view'), scene, showError);
  const panel = new KeyframePanel($('side-by-side'));
  const status = $('status');
  viewer.onFrame = (stats) => { status.textContent = formatStats(stats); };
  setInterval(() => { status.textContent = formatStats(viewer.stats()); }, 1000);

  const goToKeyframe = async (k) => {
    $('goto-keyframe-input').value = String(k);
    const [, comparison] = await Promise.all([viewer.showKeyframe(k), viewer.comparer.compare(k)]);
    panel.show(k, scene.keyframes[k], comparison);
    return { psnr: comparison.psnr };
  };
  wireControls(viewer, goToKeyframe);
  await viewer.firstFrame();

  const query = new URLSearchParams(location.search);
  if (query.has('nav')) {
    viewer.setNavigationMode(query.get('nav'));
    $('nav-mode').value = query.get('nav');
  }
  if (query.has('mode')) await setColorMode(viewer, query.get('mode'));
  if (query.has('keyframe')) await goToKeyframe(Number(query.get('keyframe')));
  return { viewer, goToKeyframe };
}

const started = start();
let app = null;
started.then((value) => { app = value; }, () => {});
const ready = started.then(() => undefined);
ready.catch((error) => {
  showError(error);
  $('status').textContent = 'not loaded';
});
const after = (use) => (...args) => started.then((value) => use(value, ...args));

window.rgbdsViewer = {
  ready,
  setColorMode: after(({ viewer }, mode) => setColorMode(viewer, mode)),
  colorMode: () => app?.viewer.colorMode ?? 'rgb',
  goToKeyframe: after(({ goToKeyframe }, k) => goToKeyframe(k)),
  renderKeyframe: after(async ({ viewer }, k) => asPixels(await viewer.comparer.render(k))),
  keyframeImage: after(async ({ viewer }, k) => {
    const image = await viewer.comparer.image(k);
    if (!image) throw new Error(`keyframe ${k} has no image`);
    return asPixels(image);
  }),
  benchmark: after(async ({ viewer }, { frames = 60 } = {}) => {
    const { frameMs, sortMs } = await viewer.benchmark(frames);
    const sorted = (values) => [...values].sort((a, b) => a - b);
    const at = (values, q) => (values.length ? sorted(values)[Math.min(values.length - 1, Math.floor(q * values.length))] : null);
    const mean = (values) => (values.length ? values.reduce((a, b) => a + b, 0) / values.length : null);
    return {
      frames, frame_ms_mean: mean(frameMs), frame_ms_median: at(frameMs, 0.5), frame_ms_p95: at(frameMs, 0.95),
      sorts: sortMs.length, sort_ms_mean: mean(sortMs), sort_ms_median: at(sortMs, 0.5),
    };
  }),
  keyframePsnr: after(async ({ viewer }, k) => {
    const { psnr } = await viewer.comparer.compare(k);
    if (psnr === null) throw new Error(`keyframe ${k} has no image: no PSNR`);
    return psnr;
  }),
  stats: () => app?.viewer.stats() ?? { gaussians: 0, drawn: 0, fps: 0, sortMs: 0, lastFrameMs: 0 },
};
