// Pixel buffers: PSNR and the conversions between GL read-backs and top-first 8-bit RGBA.

/**
 * PSNR in dB of the RGB channels of two RGBA8 images (MAX 255, over all pixels); Infinity when equal.
 * @param {Uint8Array|Uint8ClampedArray} a [H, W, 4]
 * @param {Uint8Array|Uint8ClampedArray} b [H, W, 4]
 */
export function psnrRgb(a, b) {
  if (a.length !== b.length) throw new Error(`PSNR of images of different sizes (${a.length / 4} vs ${b.length / 4} pixels)`);
  let squared = 0;
  for (let i = 0; i < a.length; i += 4) {
    const dr = a[i] - b[i];
    const dg = a[i + 1] - b[i + 1];
    const db = a[i + 2] - b[i + 2];
    squared += dr * dr + dg * dg + db * db;
  }
  const mse = squared / ((a.length / 4) * 3);
  return mse === 0 ? Infinity : 10 * Math.log10((255 * 255) / mse);
}

/**
 * Top-row-first RGBA8 from a GL read-back (bottom row first), either 8-bit or float (rounded).
 * @param {Uint8Array|Float32Array} pixels [H, W, 4], bottom row first
 */
export function topFirstRgba8(pixels, width, height) {
  const out = new Uint8Array(width * height * 4);
  const rowLength = width * 4;
  const isFloat = pixels instanceof Float32Array;
  for (let row = 0; row < height; row++) {
    const from = (height - 1 - row) * rowLength;
    const to = row * rowLength;
    for (let i = 0; i < rowLength; i++) {
      const v = pixels[from + i];
      out[to + i] = isFloat ? Math.round(Math.min(1, Math.max(0, v)) * 255) : v;
    }
  }
  return out;
}

/** Base64 of a byte array (the test hooks return pixels through JSON). */
export function toBase64(bytes) {
  let binary = '';
  const chunk = 0x8000;
  for (let i = 0; i < bytes.length; i += chunk) {
    binary += String.fromCharCode.apply(null, bytes.subarray(i, i + chunk));
  }
  return btoa(binary);
}
