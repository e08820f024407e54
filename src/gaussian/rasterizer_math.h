#pragma once

// Per-Gaussian maths of the isotropic rasterizer, shared by the forward and the backward pass and
// by both back-ends: the view transform, projection, screen extent, spherical harmonics, and the
// vector-Jacobian products (VJPs) that chain a Gaussian's screen-space gradient to its parameters.
//
// Everything here is a small inline function on scalars, fixed arrays and GLM vectors and
// matrices (no std:: containers, no allocation, no exceptions), so that the CUDA back-end compiles
// the same code for the device: RGBDS_RASTER_FN adds __host__ __device__ under nvcc, and GLM's own
// functions are host and device alike there. Templated on the scalar type: both back-ends project
// and chain in double (one Gaussian at a time, cheap) and rasterize in float.

#include <cmath>
#include <cstdint>
#include <cstring>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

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
using Vec3 = glm::vec<3, T, glm::defaultp>;
template <typename T>
using Mat3 = glm::mat<3, 3, T, glm::defaultp>;

// A pinhole view as the projection sees it.
template <typename T>
struct ViewGeometry {
  Mat3<T> rotation;     // world to camera
  Vec3<T> translation;  // world to camera
  Vec3<T> centre;       // the camera centre in the world: -rotation^T translation
  T fx, fy, cx, cy;
  T near, far;  // the depth range a Gaussian's centre must lie in
};

// p_cam = R mu + t.
template <typename T>
RGBDS_RASTER_FN Vec3<T> ToCamera(const ViewGeometry<T>& view, const Vec3<T>& mu) {
  return view.rotation * mu + view.translation;
}

// The unit view direction (mu - camera centre) / |.| that the SH colour is evaluated at (zero when
// mu is the centre); *norm gets |mu - centre|.
template <typename T>
RGBDS_RASTER_FN Vec3<T> ViewDirection(const ViewGeometry<T>& view, const Vec3<T>& mu, T* norm) {
  const Vec3<T> ray = mu - view.centre;
  *norm = glm::length(ray);
  return *norm > T(0) ? ray / *norm : Vec3<T>(T(0));
}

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
RGBDS_RASTER_FN bool ProjectGaussian(const ViewGeometry<T>& view, const Vec3<T>& p_cam, T radius,
                                     T log_opacity, ScreenGaussian<T>* out) {
  const T z = p_cam.z;
  if (!(z > view.near && z < view.far)) return false;
  if (log_opacity < T(kLogMinAlpha)) return false;
  const T inv_z = T(1) / z;
  out->mean_u = view.fx * p_cam.x * inv_z + view.cx;
  out->mean_v = view.fy * p_cam.y * inv_z + view.cy;
  out->sigma_x = view.fx * radius * inv_z;
  out->sigma_y = view.fy * radius * inv_z;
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
RGBDS_RASTER_FN void ShBasis(int degree, const Vec3<T>& dir, T basis[16]) {
  const T x = dir.x, y = dir.y, z = dir.z;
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
RGBDS_RASTER_FN Vec3<T> ShBasisVjp(int degree, const Vec3<T>& dir, const T weight[16]) {
  const T x = dir.x, y = dir.y, z = dir.z;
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
  return Vec3<T>(gx, gy, gz);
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

// What the colour of a Gaussian needs from its model row: SH degree and coefficients
// (`sh_dc` [3], `sh_rest` [3, K - 1], K = (degree + 1)^2).
template <typename P>
struct ShRow {
  int degree;
  const P* sh_dc;
  const P* sh_rest;
  RGBDS_RASTER_FN int coefficients() const { return (degree + 1) * (degree + 1); }
};

// The SH basis at the view direction of a Gaussian at mu (the direction only from degree 1 on:
// degree 0's basis is a constant). Returns the direction; *norm gets |mu - centre| (0 at degree 0).
template <typename T>
RGBDS_RASTER_FN Vec3<T> ShBasisAt(const ViewGeometry<T>& view, const Vec3<T>& mu, int degree,
                                  T basis[16], T* norm) {
  Vec3<T> dir(T(0));
  *norm = T(0);
  if (degree > 0) dir = ViewDirection(view, mu, norm);
  ShBasis<T>(degree, dir, basis);
  return dir;
}

// The rendered colour of a Gaussian at mu: 0.5 + SH, clamped at 0 per channel.
template <typename T, typename P>
RGBDS_RASTER_FN Vec3<T> ShadeColour(const ViewGeometry<T>& view, const Vec3<T>& mu,
                                    const ShRow<P>& sh) {
  T basis[16];
  T norm;
  ShBasisAt(view, mu, sh.degree, basis, &norm);
  Vec3<T> colour;
  for (int c = 0; c < 3; ++c) {
    const T value = ShColourChannel<T, P>(sh.coefficients(), basis, sh.sh_dc, sh.sh_rest, c);
    colour[c] = value > T(0) ? value : T(0);
  }
  return colour;
}

// dL/d(screen quantities) of one projected Gaussian, summed over its pixels: the centre (pixels),
// log(r / z) (both sigmas scale with it), ln(opacity), z through the depth output only, the
// colour and the semantic colour.
template <typename T>
struct ScreenGradient {
  T mean_u, mean_v;
  T log_scale;
  T log_opacity;
  T depth;
  T colour[3];
  T semantic[3];
};

// dL/d(parameters) of one Gaussian, except the SH rest coefficients (ChainToParameters adds those
// in place).
template <typename T>
struct ParameterGradient {
  Vec3<T> position;
  T log_radius;
  T opacity_logit;
  T sh_dc[3];
  T semantic[3];
};

// Chains a Gaussian's screen-space gradient to its parameters: through u = fx x / z + cx,
// v = fy y / z + cy, log(r / z) and z to the camera frame and back to the world by R^T; through
// the SH colour (zero where the clamp at 0 was active) to the coefficients and, from degree 1 on,
// through the normalised view direction to the position; through ln(sigmoid(l)) to the logit.
// `d_sh_rest` ([3, K - 1]) gets the rest coefficients' gradients added, rounded to P one by one.
template <typename T, typename P>
RGBDS_RASTER_FN ParameterGradient<T> ChainToParameters(const ViewGeometry<T>& view,
                                                       const Vec3<T>& mu, P opacity_logit,
                                                       const ShRow<P>& sh,
                                                       const ScreenGradient<T>& d, P* d_sh_rest) {
  ParameterGradient<T> out;
  const Vec3<T> p = ToCamera(view, mu);
  const T inv_z = T(1) / p.z;
  const Vec3<T> d_cam(d.mean_u * view.fx * inv_z, d.mean_v * view.fy * inv_z,
                      d.depth - d.log_scale * inv_z -
                          (d.mean_u * view.fx * p.x + d.mean_v * view.fy * p.y) * inv_z * inv_z);
  out.position = glm::transpose(view.rotation) * d_cam;

  T basis[16];
  T norm;
  const Vec3<T> dir = ShBasisAt(view, mu, sh.degree, basis, &norm);
  const int coefficients = sh.coefficients();
  T basis_weight[16] = {};
  for (int c = 0; c < 3; ++c) {
    const T value = ShColourChannel<T, P>(coefficients, basis, sh.sh_dc, sh.sh_rest, c);
    const T d_colour = value < T(0) ? T(0) : d.colour[c];
    out.sh_dc[c] = basis[0] * d_colour;
    for (int k = 1; k < coefficients; ++k) {
      d_sh_rest[c * (coefficients - 1) + k - 1] += static_cast<P>(basis[k] * d_colour);
      basis_weight[k] += d_colour * sh.sh_rest[c * (coefficients - 1) + k - 1];
    }
    out.semantic[c] = d.semantic[c];
  }
  if (sh.degree > 0 && norm > T(0)) {
    // Through dir = ray / |ray|: (I - dir dir^T) / |ray|.
    const Vec3<T> d_dir = ShBasisVjp<T>(sh.degree, dir, basis_weight);
    out.position += (d_dir - glm::dot(d_dir, dir) * dir) / norm;
  }
  out.log_radius = d.log_scale;
  const T opacity = Sigmoid<T>(static_cast<T>(opacity_logit));
  out.opacity_logit = d.log_opacity * (T(1) - opacity);
  return out;
}

}  // namespace rgbds::raster
