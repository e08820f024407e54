// Back-to-front orders of Gaussians by view depth. Pure functions: the sort worker runs them for the
// interactive view and for the keyframe renders. Equal depths come in decreasing index order, which
// is the CPU rasteriser's front-to-back order (ties by index) reversed.

/** The rendering rule's depth range: a Gaussian is drawn only when NEAR < z < FAR. */
export const NEAR = 0.01;
export const FAR = 100;

const BUCKETS = 1 << 16;

/**
 * View depth z = zRow . (x, y, z, 1) of every position.
 * @param {Float32Array} positions [N, 3]
 * @param {ArrayLike<number>} zRow the third row of the 4x4 view-from-world matrix
 * @param {Float32Array} depths [N], written
 */
export function viewDepths(positions, zRow, depths) {
  const [a, b, c, d] = zRow;
  for (let i = 0, n = depths.length; i < n; i++) {
    depths[i] = a * positions[3 * i] + b * positions[3 * i + 1] + c * positions[3 * i + 2] + d;
  }
}

const isVisible = (z) => z > NEAR && z < FAR;

/**
 * Indices of the visible depths, farthest first, by one counting-sort pass over 16-bit quantised
 * depths: O(N), and the quantisation error (range / 65536) is invisible at interactive rates.
 * @param {Float32Array} depths [N]
 * @returns {Uint32Array} [visible count]
 */
export function sortBackToFrontQuantised(depths) {
  const n = depths.length;
  let zMin = Infinity;
  let zMax = -Infinity;
  let visible = 0;
  for (let i = 0; i < n; i++) {
    const z = depths[i];
    if (!isVisible(z)) continue;
    visible++;
    if (z < zMin) zMin = z;
    if (z > zMax) zMax = z;
  }
  const keys = new Uint16Array(n);
  const counts = new Uint32Array(BUCKETS);
  const toKey = zMax > zMin ? (BUCKETS - 1) / (zMax - zMin) : 0;
  for (let i = 0; i < n; i++) {
    const z = depths[i];
    if (!isVisible(z)) continue;
    // Key 0 is the farthest, so ascending keys run back to front.
    const key = ((zMax - z) * toKey) | 0;
    keys[i] = key;
    counts[key]++;
  }
  prefixSum(counts);
  const order = new Uint32Array(visible);
  for (let i = n - 1; i >= 0; i--) {
    if (isVisible(depths[i])) order[counts[keys[i]]++] = i;
  }
  return order;
}

/**
 * Indices of the visible depths, farthest first, exactly: a stable two-pass (16 + 16 bit) LSD radix
 * sort on the float bits, which order like the values for positive floats.
 * @param {Float32Array} depths [N]
 * @returns {Uint32Array} [visible count]
 */
export function sortBackToFrontExact(depths) {
  const n = depths.length;
  let visible = 0;
  for (let i = 0; i < n; i++) if (isVisible(depths[i])) visible++;
  const bits = new Uint32Array(depths.buffer, depths.byteOffset, n);
  const indices = new Uint32Array(visible);
  const keys = new Uint32Array(visible);
  for (let i = n - 1, j = 0; i >= 0; i--) {
    if (!isVisible(depths[i])) continue;
    indices[j] = i;
    keys[j++] = ~bits[i] >>> 0; // complemented: ascending keys are descending depths
  }
  const low = radixPass(indices, keys, 0);
  return radixPass(low.indices, low.keys, 16).indices;
}

function radixPass(indices, keys, shift) {
  const counts = new Uint32Array(BUCKETS);
  for (let j = 0; j < keys.length; j++) counts[(keys[j] >>> shift) & 0xffff]++;
  prefixSum(counts);
  const outIndices = new Uint32Array(indices.length);
  const outKeys = new Uint32Array(keys.length);
  for (let j = 0; j < keys.length; j++) {
    const slot = counts[(keys[j] >>> shift) & 0xffff]++;
    outIndices[slot] = indices[j];
    outKeys[slot] = keys[j];
  }
  return { indices: outIndices, keys: outKeys };
}

/** In place: counts[k] becomes the number of entries below bucket k. */
function prefixSum(counts) {
  let total = 0;
  for (let k = 0; k < counts.length; k++) {
    const c = counts[k];
    counts[k] = total;
    total += c;
  }
}
