#pragma once

// Per-Gaussian maths of the isotropic rasterizer, shared by the forward and the backward pass:
// projection, screen extent, spherical harmonics, and their vector-Jacobian products (VJPs).
//
// Everything here is a small inline function on plain scalars and fixed arrays (no std::
// containers, no allocation, no exceptions) so that a CUDA back-end can reuse it by adding
// __host__ __device__ to RGBDS_RASTER_FN (done when nvcc compiles it). Templated on the scalar
// type: the CPU back-end projects in double (one Gaussian at a time, cheap) and rasterizes in
// float.

#include <cmath>
#include <cstdint>
#include <cstring>

#ifndef RGBDS_RASTER_FN
#ifdef __CUDACC__
#define RGBDS_RASTER_FN __host__ __device__ inline
#else
#define RGBDS_RASTER_FN inline
#endif
#endif

namespace rgbds::raster {

// Compositing constants (3DGS's): a Gaussian is skipped at a pixel where alpha < 1/255; alpha is
// clamped at kMaxAlpha; a pixel stops before the Gaussian that would bring T below
// kMinTransmittance; the support is cut at 3 sigma (Mahalanobis q <= kMaxMahalanobis).
inline constexpr float kMinAlpha = 1.0f / 255.0f;
inline constexpr float kMaxAlpha = 0.99f;
inline constexpr float kMinTransmittance = 1e-4f;
inline constexpr float kMaxMahalanobis = 9.0f;  // (3 sigma)^2
// ln(1 / 255): log-alpha threshold matching kMinAlpha.
inline constexpr float kLogMinAlpha = -5.541263545158426f;

// The real SH basis of 3DGS (degree <= 3), sign convention included.
inline constexpr double kShC1 = 0.4886025119029199;
// One scalar per coefficient rather than arrays: device code may read namespace-scope constexpr
// scalars but not arrays (the CUDA back-end compiles these functions for the GPU).
inline constexpr double kShC2_0 = 1.0925484305920792, kShC2_1 = -1.0925484305920792,
                        kShC2_2 = 0.31539156525252005, kShC2_3 = -1.0925484305920792,
                        kShC2_4 = 0.5462742152960396;
inline constexpr double kShC3_0 = -0.5900435899266435, kShC3_1 = 2.890611442640554,
                        kShC3_2 = -0.4570457994644658, kShC3_3 = 0.3731763325901154,
                        kShC3_4 = -0.4570457994644658, kShC3_5 = 1.445305721320277,
                        kShC3_6 = -0.5900435899266435;
inline constexpr double kShC0d = 0.28209479177387814;

template <typename T>
RGBDS_RASTER_FN T Sigmoid(T x) {
  return T(1) / (T(1) + std::exp(-x));
}

// log(sigmoid(l)) = -log(1 + e^-l), written stably for both signs.
template <typename T>
RGBDS_RASTER_FN T LogSigmoid(T l) {
  return l >= T(0) ? -std::log1p(std::exp(-l)) : l - std::log1p(std::exp(l));
}

// The bits of a float and back (std::memcpy on the host, the intrinsics on the device).
RGBDS_RASTER_FN std::int32_t FloatBits(float value) {
#ifdef __CUDA_ARCH__
  return __float_as_int(value);
#else
  std::int32_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  return bits;
#endif
}
RGBDS_RASTER_FN float BitsFloat(std::int32_t bits) {
#ifdef __CUDA_ARCH__
  return __int_as_float(bits);
#else
  float value;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
#endif
}

// exp(x) for x <= 0 in float, written so that GCC vectorises it inside `omp simd` loops: no libm
// call and no std::floor (GCC does not vectorise floorf without -fno-trapping-math). The nearest
// integer n = round(x / ln2) comes from adding 1.5 * 2^23 (round to nearest in float arithmetic),
// whose low mantissa bits then hold n; Cody-Waite reduction r = x - n ln2 (|r| <= ln2 / 2) and
// Cephes' degree-5 minimax polynomial for e^r. Maximum relative error 2.5e-7 on [-87, 0]
// (rasterizer_forward_test checks it against std::exp in double); inputs below -87 give
// ~exp(-87) (never composited: far below 1/255).
RGBDS_RASTER_FN float FastExp(float x) {
  constexpr float kRoundMagic = 12582912.0f;  // 1.5 * 2^23
  x = x < -87.0f ? -87.0f : x;
  const float shifted = std::fma(x, 1.44269504088896341f, kRoundMagic);
  const float n = shifted - kRoundMagic;
  float r = std::fma(n, -0.693359375f, x);  // ln2 split: the high part times n is exact
  r = std::fma(n, 2.12194440e-4f, r);
  float p = 1.9875691500e-4f;
  p = std::fma(p, r, 1.3981999507e-3f);
  p = std::fma(p, r, 8.3334519073e-3f);
  p = std::fma(p, r, 4.1665795894e-2f);
  p = std::fma(p, r, 1.6666665459e-1f);
  p = std::fma(p, r, 5.0000001201e-1f);
  const float er = std::fma(p, r * r, r + 1.0f);
  const std::int32_t bits = (FloatBits(shifted) - 0x4B400000 + 127) << 23;  // 2^n
  return er * BitsFloat(bits);
}

// The radius exp(log_radius) and log-opacity ln(sigmoid(opacity_logit)) a back-end projects with:
// computed in double and rounded to float once, so that they are the correctly rounded float
// values on every back-end (libm's float exp/log1p and CUDA's differ in the last bit, and a last
// bit of log_opacity moves the alpha >= 1/255 threshold that decides whether a Gaussian
// composites at a pixel). Returned widened to double for the double-precision projection.
RGBDS_RASTER_FN void RadiusAndLogOpacity(float log_radius, float opacity_logit, double* radius,
                                         double* log_opacity) {
  *radius = static_cast<float>(std::exp(static_cast<double>(log_radius)));
  *log_opacity = static_cast<float>(LogSigmoid<double>(static_cast<double>(opacity_logit)));
}

// log-alpha threshold of a Gaussian: max(ln(1/255), log_opacity - 9/2) (see ScreenGaussian).
template <typename T>
RGBDS_RASTER_FN T MinPower(T log_opacity) {
  const T cut = log_opacity - T(0.5) * T(kMaxMahalanobis);
  return cut > T(kLogMinAlpha) ? cut : T(kLogMinAlpha);
}

// A Gaussian seen from the camera: what the compositing loop needs per Gaussian. The log-alpha
// at pixel (px, py) is
//   power = log_opacity + a (px - mean_u)^2 + b (py - mean_v)^2,  a = -1 / (2 sigma_x^2), b alike,
// and the Gaussian contributes there iff power >= min_power, where
//   min_power = max(ln(1/255), log_opacity - 9 / 2)
// encodes both alpha >= 1/255 and the 3-sigma cut q <= 9 in one comparison.
template <typename T>
struct ScreenGaussian {
  T mean_u, mean_v;  // pixel coordinates of the projected centre
  T sigma_x, sigma_y;
  T a, b;  // -1 / (2 sigma^2)
  T depth;
  T log_opacity;
  T min_power;
};

// Projects camera-frame centre p_cam with world radius `radius` and log-opacity
// LogSigmoid(opacity_logit). Returns false when the Gaussian is culled (z outside (near, far) or
// opacity below 1/255).
template <typename T>
RGBDS_RASTER_FN bool ProjectGaussian(const T p_cam[3], T radius, T log_opacity, T fx, T fy, T cx,
                                     T cy, T near, T far, ScreenGaussian<T>* out) {
  const T z = p_cam[2];
  if (!(z > near && z < far)) return false;
  if (log_opacity < T(kLogMinAlpha)) return false;
  const T inv_z = T(1) / z;
  out->mean_u = fx * p_cam[0] * inv_z + cx;
  out->mean_v = fy * p_cam[1] * inv_z + cy;
  out->sigma_x = fx * radius * inv_z;
  out->sigma_y = fy * radius * inv_z;
  out->a = T(-0.5) / (out->sigma_x * out->sigma_x);
  out->b = T(-0.5) / (out->sigma_y * out->sigma_y);
  out->depth = z;
  out->log_opacity = log_opacity;
  out->min_power = MinPower(log_opacity);
  return true;
}

// Inclusive pixel rectangle that holds every pixel where a Gaussian can contribute: the box
// around the ellipse q <= q_max = 2 (log_opacity - min_power) = min(9, 2 ln(255 o)), whose half
// widths are sqrt(q_max) sigma = sqrt(q_max / (-2 a)). A relative margin of 1e-3 (plus 1e-3 px)
// keeps boundary pixels in despite rounding: the exact test is min_power, applied per pixel, so
// the margin only costs evaluations. Returns false when the rectangle misses the image.
struct PixelRect {
  int x0, y0, x1, y1;  // inclusive
};

template <typename T>
RGBDS_RASTER_FN bool ScreenExtent(T mean_u, T mean_v, T a, T b, T log_opacity, int width,
                                  int height, PixelRect* rect) {
  const T q_max = T(2) * (log_opacity - MinPower(log_opacity));
  const T ex = std::sqrt(q_max / (T(-2) * a)) * T(1.001) + T(1e-3);
  const T ey = std::sqrt(q_max / (T(-2) * b)) * T(1.001) + T(1e-3);
  const T fx0 = std::ceil(mean_u - ex), fx1 = std::floor(mean_u + ex);
  const T fy0 = std::ceil(mean_v - ey), fy1 = std::floor(mean_v + ey);
  if (!(fx1 >= T(0) && fy1 >= T(0) && fx0 <= T(width - 1) && fy0 <= T(height - 1))) return false;
  // A Gaussian smaller than a pixel can fall between two pixel rows (or columns): its support then
  // holds no pixel centre, and it is empty, not a one-row rectangle with y0 > y1.
  if (fx0 > fx1 || fy0 > fy1) return false;
  rect->x0 = fx0 < T(0) ? 0 : static_cast<int>(fx0);
  rect->y0 = fy0 < T(0) ? 0 : static_cast<int>(fy0);
  rect->x1 = fx1 > T(width - 1) ? width - 1 : static_cast<int>(fx1);
  rect->y1 = fy1 > T(height - 1) ? height - 1 : static_cast<int>(fy1);
  return true;
}

// Real SH basis values Y_k(dir), k < (degree + 1)^2, dir a unit vector (3DGS's convention).
template <typename T>
RGBDS_RASTER_FN void ShBasis(int degree, const T dir[3], T basis[16]) {
  const T x = dir[0], y = dir[1], z = dir[2];
  basis[0] = T(kShC0d);
  if (degree < 1) return;
  basis[1] = T(-kShC1) * y;
  basis[2] = T(kShC1) * z;
  basis[3] = T(-kShC1) * x;
  if (degree < 2) return;
  const T xx = x * x, yy = y * y, zz = z * z;
  basis[4] = T(kShC2_0) * x * y;
  basis[5] = T(kShC2_1) * y * z;
  basis[6] = T(kShC2_2) * (T(2) * zz - xx - yy);
  basis[7] = T(kShC2_3) * x * z;
  basis[8] = T(kShC2_4) * (xx - yy);
  if (degree < 3) return;
  basis[9] = T(kShC3_0) * y * (T(3) * xx - yy);
  basis[10] = T(kShC3_1) * x * y * z;
  basis[11] = T(kShC3_2) * y * (T(4) * zz - xx - yy);
  basis[12] = T(kShC3_3) * z * (T(2) * zz - T(3) * xx - T(3) * yy);
  basis[13] = T(kShC3_4) * x * (T(4) * zz - xx - yy);
  basis[14] = T(kShC3_5) * z * (xx - yy);
  basis[15] = T(kShC3_6) * x * (xx - T(3) * yy);
}

// d(sum_k weight_k Y_k) / d(dir), treating dir's components as independent (the normalisation is
// chained by the caller).
template <typename T>
RGBDS_RASTER_FN void ShBasisVjp(int degree, const T dir[3], const T weight[16], T d_dir[3]) {
  const T x = dir[0], y = dir[1], z = dir[2];
  T gx = T(0), gy = T(0), gz = T(0);
  if (degree >= 1) {
    gy += T(-kShC1) * weight[1];
    gz += T(kShC1) * weight[2];
    gx += T(-kShC1) * weight[3];
  }
  if (degree >= 2) {
    gx += T(kShC2_0) * y * weight[4];
    gy += T(kShC2_0) * x * weight[4];
    gy += T(kShC2_1) * z * weight[5];
    gz += T(kShC2_1) * y * weight[5];
    gx += T(kShC2_2) * T(-2) * x * weight[6];
    gy += T(kShC2_2) * T(-2) * y * weight[6];
    gz += T(kShC2_2) * T(4) * z * weight[6];
    gx += T(kShC2_3) * z * weight[7];
    gz += T(kShC2_3) * x * weight[7];
    gx += T(kShC2_4) * T(2) * x * weight[8];
    gy += T(kShC2_4) * T(-2) * y * weight[8];
  }
  if (degree >= 3) {
    const T xx = x * x, yy = y * y, zz = z * z;
    // Y9 = c y (3xx - yy)
    gx += T(kShC3_0) * T(6) * x * y * weight[9];
    gy += T(kShC3_0) * (T(3) * xx - T(3) * yy) * weight[9];
    // Y10 = c x y z
    gx += T(kShC3_1) * y * z * weight[10];
    gy += T(kShC3_1) * x * z * weight[10];
    gz += T(kShC3_1) * x * y * weight[10];
    // Y11 = c y (4zz - xx - yy)
    gx += T(kShC3_2) * T(-2) * x * y * weight[11];
    gy += T(kShC3_2) * (T(4) * zz - xx - T(3) * yy) * weight[11];
    gz += T(kShC3_2) * T(8) * y * z * weight[11];
    // Y12 = c z (2zz - 3xx - 3yy)
    gx += T(kShC3_3) * T(-6) * x * z * weight[12];
    gy += T(kShC3_3) * T(-6) * y * z * weight[12];
    gz += T(kShC3_3) * (T(6) * zz - T(3) * xx - T(3) * yy) * weight[12];
    // Y13 = c x (4zz - xx - yy)
    gx += T(kShC3_4) * (T(4) * zz - T(3) * xx - yy) * weight[13];
    gy += T(kShC3_4) * T(-2) * x * y * weight[13];
    gz += T(kShC3_4) * T(8) * x * z * weight[13];
    // Y14 = c z (xx - yy)
    gx += T(kShC3_5) * T(2) * x * z * weight[14];
    gy += T(kShC3_5) * T(-2) * y * z * weight[14];
    gz += T(kShC3_5) * (xx - yy) * weight[14];
    // Y15 = c x (xx - 3yy)
    gx += T(kShC3_6) * (T(3) * xx - T(3) * yy) * weight[15];
    gy += T(kShC3_6) * T(-6) * x * y * weight[15];
  }
  d_dir[0] = gx;
  d_dir[1] = gy;
  d_dir[2] = gz;
}

// Unclamped colour of channel c: 0.5 + sum_k Y_k sh_k. `sh_dc` is [3], `sh_rest` is [3, K - 1].
template <typename T, typename P>
RGBDS_RASTER_FN T ShColourChannel(int coefficients, const T basis[16], const P* sh_dc,
                                  const P* sh_rest, int channel) {
  T value = T(0.5) + basis[0] * T(sh_dc[channel]);
  const P* rest = sh_rest + channel * (coefficients - 1);
  for (int k = 1; k < coefficients; ++k) value += basis[k] * T(rest[k - 1]);
  return value;
}

}  // namespace rgbds::raster
