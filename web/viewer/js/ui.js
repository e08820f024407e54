// Page text and panels: header, class legend, status line, side-by-side keyframe panel.

const METRIC_LABELS = {
  psnr_db: ['PSNR', 'dB'],
  ssim: ['SSIM', ''],
  lpips: ['LPIPS', ''],
  miou: ['mIoU', ''],
  ate_rmse_cm: ['ATE RMSE', 'cm'],
  depth_l1_cm: ['depth L1', 'cm'],
};

/** "PSNR 24.19 dB · ATE RMSE 0.72 cm"; unknown keys appear as "key value". */
export function formatMetrics(metrics) {
  return Object.entries(metrics)
    .filter(([, value]) => typeof value === 'number' && Number.isFinite(value))
    .map(([key, value]) => {
      const [label, unit] = METRIC_LABELS[key] ?? [key, ''];
      return `${label} ${Number(value.toFixed(3))}${unit ? ` ${unit}` : ''}`;
    })
    .join(' · ');
}

export function formatStats({ gaussians, drawn, fps, sortMs, lastFrameMs }) {
  return `${gaussians.toLocaleString('en-US')} Gaussians (${drawn.toLocaleString('en-US')} in view) · ` +
    `${fps} fps · sort ${sortMs.toFixed(1)} ms · frame ${lastFrameMs.toFixed(1)} ms`;
}

export const formatPsnr = (psnr) => (psnr === null ? 'PSNR: no image' : `PSNR ${psnr.toFixed(2)} dB`);

export function renderHeader(document, scene) {
  document.title = `${scene.title} · RGBDS-SLAM map`;
  document.getElementById('title').textContent = scene.title || 'RGBDS-SLAM map';
  const run = scene.run;
  const about = [run.layout, run.frames && `${run.frames} frames`, run.device].filter(Boolean).join(' · ');
  document.getElementById('metrics').textContent = [about, formatMetrics(scene.metrics)].filter(Boolean).join(' — ');
}

/** Colour swatch and name per semantic class. */
export function renderLegend(element, classes) {
  element.replaceChildren(...classes.map(({ id, name, color }) => {
    const row = document.createElement('li');
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = `rgb(${color.join(',')})`;
    row.append(swatch, `${name ?? `class ${id}`}`);
    return row;
  }));
}

/** The side-by-side panel: keyframe render, keyframe image, PSNR. */
export class KeyframePanel {
  constructor(element) {
    this.element = element;
    this.heading = element.querySelector('h2');
    this.renderCanvas = element.querySelector('#keyframe-render');
    this.imageCanvas = element.querySelector('#keyframe-image');
    this.missing = element.querySelector('#image-missing');
    this.psnr = element.querySelector('#psnr');
    element.querySelector('#close-side-by-side').addEventListener('click', () => { element.hidden = true; });
  }

  show(k, keyframe, { render, image, psnr }) {
    this.heading.textContent = `Keyframe ${k} (frame ${keyframe.frame ?? '?'})`;
    putPixels(this.renderCanvas, render);
    this.imageCanvas.hidden = !image;
    this.missing.hidden = Boolean(image);
    if (image) putPixels(this.imageCanvas, image);
    this.psnr.textContent = formatPsnr(psnr);
    this.element.hidden = false;
  }
}

function putPixels(canvas, { width, height, rgba }) {
  canvas.width = width;
  canvas.height = height;
  const pixels = new ImageData(new Uint8ClampedArray(rgba.buffer, rgba.byteOffset, rgba.length), width, height);
  canvas.getContext('2d').putImageData(pixels, 0, 0);
}
