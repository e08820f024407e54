import assert from 'node:assert/strict';
import test from 'node:test';
import { formatMetrics, formatPsnr, formatStats } from '../js/ui.js';

test('metrics are labelled with units; non-numbers are left out', () => {
  assert.equal(formatMetrics({ psnr_db: 24.186999, ate_rmse_cm: 0.7153, note: 'x', fps: 30 }), 'PSNR 24.187 dB · ATE RMSE 0.715 cm · fps 30');
  assert.equal(formatMetrics({}), '');
});

test('status and PSNR text', () => {
  assert.equal(formatStats({ gaussians: 1234567, drawn: 1000, fps: 60, sortMs: 12.34, lastFrameMs: 1 }),
    '1,234,567 Gaussians (1,000 in view) · 60 fps · sort 12.3 ms · frame 1.0 ms');
  assert.equal(formatPsnr(null), 'PSNR: no image');
  assert.equal(formatPsnr(25.456), 'PSNR 25.46 dB');
});
