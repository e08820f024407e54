#include "rgbds/gaussian/gaussian_map_io.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>
#include <utility>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

constexpr BinaryFileKind kGaussianMapKind{
    {'R', 'G', 'B', 'D', 'S', 'G', 'S', 'M'}, "Gaussian map", 4};

// Version 3 adds each keyframe's exposure (gain, bias, Adam moments and step count) after its
// counters; earlier versions read as identity exposures. Version 4 adds the contribution
// statistics after the moment steps; earlier versions read as no view counted.
constexpr std::size_t kExposureBytes = (3 + 3 + 6 + 6) * 4 + 8;

void WriteExposure(const Exposure& exposure, BinaryFileWriter* out) {
  for (float value : exposure.gain) out->F32(value);
  for (float value : exposure.bias) out->F32(value);
  for (float value : exposure.first) out->F32(value);
  for (float value : exposure.second) out->F32(value);
  out->I64(exposure.steps);
}

Exposure ReadExposure(BinaryFileReader* in, std::uint32_t keyframe) {
  Exposure exposure;
  for (float& value : exposure.gain) value = in->F32();
  for (float& value : exposure.bias) value = in->F32();
  for (float& value : exposure.first) value = in->F32();
  for (float& value : exposure.second) value = in->F32();
  exposure.steps = in->I64();
  for (int c = 0; c < 3; ++c) {
    if (!(std::isfinite(exposure.gain[c]) && exposure.gain[c] > 0.0f) ||
        !std::isfinite(exposure.bias[c])) {
      in->Fail(
          "keyframe {} has exposure gain {} and bias {}, expected a finite gain > 0 and a "
          "finite bias",
          keyframe, exposure.gain[c], exposure.bias[c]);
    }
  }
  if (exposure.steps < 0) in->Fail("keyframe {} has {} exposure steps", keyframe, exposure.steps);
  return exposure;
}

static_assert(sizeof(long long) == sizeof(std::int64_t), "iterations are saved as int64");

void WriteCamera(const PinholeCamera& camera, BinaryFileWriter* out) {
  out->I32(camera.width());
  out->I32(camera.height());
  const Distortion& d = camera.distortion();
  for (const double value :
       {camera.fx(), camera.fy(), camera.cx(), camera.cy(), d.k1, d.k2, d.p1, d.p2, d.k3}) {
    out->F64(value);
  }
}

PinholeCamera ReadCamera(BinaryFileReader* in) {
  const int width = in->I32();
  const int height = in->I32();
  double values[9];
  for (double& value : values) value = in->F64();
  PinholeCamera camera(width, height, values[0], values[1], values[2], values[3],
                       Distortion{values[4], values[5], values[6], values[7], values[8]});
  camera.Check(in->name() + " camera");
  return camera;
}

bool SameCamera(const PinholeCamera& a, const PinholeCamera& b) {
  const Distortion& da = a.distortion();
  const Distortion& db = b.distortion();
  return a.width() == b.width() && a.height() == b.height() && a.fx() == b.fx() &&
         a.fy() == b.fy() && a.cx() == b.cx() && a.cy() == b.cy() && da.k1 == db.k1 &&
         da.k2 == db.k2 && da.p1 == db.p1 && da.p2 == db.p2 && da.k3 == db.k3;
}

std::string Describe(const PinholeCamera& camera) {
  return fmt::format("{}x{} fx {} fy {} cx {} cy {}", camera.width(), camera.height(), camera.fx(),
                     camera.fy(), camera.cx(), camera.cy());
}

// An array of `expected` values.
template <typename T>
std::vector<T> ReadRows(BinaryFileReader* in, std::size_t expected, const char* what) {
  std::vector<T> values = in->Array<T>();
  if (values.size() != expected) {
    in->Fail("{} holds {} values, expected {}", what, values.size(), expected);
  }
  return values;
}

GaussianModel ReadModel(BinaryFileReader* in) {
  const int sh_degree = in->I32();
  if (sh_degree < 0 || sh_degree > 3) in->Fail("SH degree is {}, expected 0 to 3", sh_degree);
  std::vector<float> position_x = in->Array<float>();
  const std::size_t n = position_x.size();
  GaussianModel model(sh_degree, std::max<std::size_t>(n, 1));
  model.Reserve(n);
  model.Append(n);
  const std::size_t rest = 3 * static_cast<std::size_t>(model.sh_coefficients() - 1);
  model.position_x = std::move(position_x);
  model.position_y = ReadRows<float>(in, n, "position_y");
  model.position_z = ReadRows<float>(in, n, "position_z");
  model.log_radius = ReadRows<float>(in, n, "log_radius");
  model.opacity_logit = ReadRows<float>(in, n, "opacity_logit");
  model.sh_dc = ReadRows<float>(in, 3 * n, "sh_dc");
  model.sh_rest = ReadRows<float>(in, rest * n, "sh_rest");
  model.semantic = ReadRows<float>(in, 3 * n, "semantic");
  model.anchor_keyframe = ReadRows<std::uint32_t>(in, n, "anchor_keyframe");
  return model;
}

void WriteModel(const GaussianModel& model, BinaryFileWriter* out) {
  out->I32(model.sh_degree());
  out->Array(model.position_x);
  out->Array(model.position_y);
  out->Array(model.position_z);
  out->Array(model.log_radius);
  out->Array(model.opacity_logit);
  out->Array(model.sh_dc);
  out->Array(model.sh_rest);
  out->Array(model.semantic);
  out->Array(model.anchor_keyframe);
}

// The header and the model: what every reader needs.
GaussianMapData ReadHead(BinaryFileReader* in) {
  GaussianMapData data;
  data.info.format_version = in->version();
  data.camera = ReadCamera(in);
  data.model = ReadModel(in);
  data.info.gaussians = data.model.size();
  data.info.sh_degree = data.model.sh_degree();
  return data;
}

void ReadRest(BinaryFileReader* in, GaussianMapData* data) {
  const std::size_t n = data->model.size();
  const std::size_t keyframes =
      in->Count(4 + 12 * 8 + 3 * 8 + (in->version() >= 3 ? kExposureBytes : 0));
  std::unordered_set<std::uint32_t> ids;
  for (std::size_t k = 0; k < keyframes; ++k) {
    GaussianKeyframeState keyframe;
    keyframe.id = in->U32();
    for (int row = 0; row < 3; ++row) {
      for (int column = 0; column < 4; ++column) {
        keyframe.T_world_cam.matrix()(row, column) = in->F64();
      }
    }
    if (!keyframe.T_world_cam.matrix().allFinite()) {
      in->Fail("keyframe {} has a non-finite pose", keyframe.id);
    }
    keyframe.uses = in->I64();
    keyframe.last_used = in->I64();
    keyframe.added_at = in->I64();
    if (in->version() >= 3) keyframe.exposure = ReadExposure(in, keyframe.id);
    if (!ids.insert(keyframe.id).second) in->Fail("keyframe {} appears twice", keyframe.id);
    data->keyframes.push_back(keyframe);
  }
  data->info.keyframes = data->keyframes.size();
  if (in->Bool()) {
    GaussianTrainingState state;
    state.iterations = in->I64();
    state.gradient_sum = ReadRows<float>(in, n, "gradient_sum");
    state.visible_count = ReadRows<std::uint32_t>(in, n, "visible_count");
    state.last_visible = ReadRows<long long>(in, n, "last_visible");
    state.random_state = in->String();
    state.seeded = in->U64();
    state.cloned = in->U64();
    state.split = in->U64();
    state.pruned = in->U64();
    state.optimizer_step = in->I64();
    const std::size_t rest = 3 * static_cast<std::size_t>(data->model.sh_coefficients() - 1);
    const std::size_t strides[8] = {1, 1, 1, 1, 1, 3, rest, 3};
    for (std::size_t s = 0; s < 8; ++s) {
      state.first_moment[s] = ReadRows<float>(in, strides[s] * n, "first moment");
      state.second_moment[s] = ReadRows<float>(in, strides[s] * n, "second moment");
    }
    // Version 1 stepped every row every iteration: its moments are all current.
    if (in->version() >= 2) {
      state.moment_step = ReadRows<long long>(in, n, "moment step");
      for (const long long step : state.moment_step) {
        if (step < 0 || step > state.optimizer_step) {
          in->Fail("a moment step is {}, expected 0 to the optimiser step {}", step,
                   state.optimizer_step);
        }
      }
    }
    if (in->version() >= 4) {
      state.contribution_max = ReadRows<float>(in, n, "contribution_max");
      state.contribution_views = ReadRows<std::uint32_t>(in, n, "contribution_views");
      state.pruned_contribution = in->U64();
      for (const float value : state.contribution_max) {
        if (!(value >= 0.0f) || !std::isfinite(value)) {
          in->Fail("a contribution is {}, expected a finite value >= 0", value);
        }
      }
    }
    data->info.iterations = state.iterations;
    data->info.has_training_state = true;
    data->training = std::move(state);
  }
  in->ExpectEnd();
}

}  // namespace

GaussianMapInfo WriteGaussianMap(const GaussianMapper& mapper, std::ostream& out,
                                 const std::string& name) {
  const GaussianModel& model = mapper.model();
  const std::vector<GaussianKeyframeState> keyframes = mapper.KeyframeStates();
  const GaussianTrainingState state = mapper.TrainingState();

  BinaryFileWriter writer(&out, kGaussianMapKind, name);
  WriteCamera(mapper.camera(), &writer);
  WriteModel(model, &writer);
  writer.U64(keyframes.size());
  for (const GaussianKeyframeState& keyframe : keyframes) {
    writer.U32(keyframe.id);
    for (int row = 0; row < 3; ++row) {
      for (int column = 0; column < 4; ++column)
        writer.F64(keyframe.T_world_cam.matrix()(row, column));
    }
    writer.I64(keyframe.uses);
    writer.I64(keyframe.last_used);
    writer.I64(keyframe.added_at);
    WriteExposure(keyframe.exposure, &writer);
  }
  writer.Bool(true);
  writer.I64(state.iterations);
  writer.Array(state.gradient_sum);
  writer.Array(state.visible_count);
  writer.Array(state.last_visible);
  writer.String(state.random_state);
  writer.U64(state.seeded);
  writer.U64(state.cloned);
  writer.U64(state.split);
  writer.U64(state.pruned);
  writer.I64(state.optimizer_step);
  for (std::size_t s = 0; s < state.first_moment.size(); ++s) {
    writer.Array(state.first_moment[s]);
    writer.Array(state.second_moment[s]);
  }
  writer.Array(state.moment_step);
  writer.Array(state.contribution_max);
  writer.Array(state.contribution_views);
  writer.U64(state.pruned_contribution);
  writer.Finish();

  GaussianMapInfo info;
  info.format_version = kGaussianMapKind.version;
  info.gaussians = model.size();
  info.keyframes = keyframes.size();
  info.sh_degree = model.sh_degree();
  info.iterations = state.iterations;
  info.has_training_state = true;
  return info;
}

GaussianMapInfo SaveGaussianMap(const GaussianMapper& mapper, const std::filesystem::path& path) {
  GaussianMapInfo info;
  WriteFileAtomically(
      path, [&](std::ostream& out) { info = WriteGaussianMap(mapper, out, path.string()); });
  return info;
}

GaussianMapData ReadGaussianMap(const std::filesystem::path& path) {
  BinaryFileReader reader = BinaryFileReader::Open(path, kGaussianMapKind);
  GaussianMapData data = ReadHead(&reader);
  ReadRest(&reader, &data);
  return data;
}

GaussianModel ReadGaussianMapModel(const std::filesystem::path& path, PinholeCamera* camera) {
  BinaryFileReader reader = BinaryFileReader::Open(path, kGaussianMapKind);
  GaussianMapData data = ReadHead(&reader);
  if (camera != nullptr) *camera = data.camera;
  return std::move(data.model);
}

void RestoreGaussianMapper(const GaussianMapData& data, const GaussianKeyframeImages& images,
                           GaussianMapper* mapper) {
  const GaussianMapperStats stats = mapper->stats();
  RGBDS_CHECK(stats.keyframes == 0 && stats.gaussians == 0,
              "cannot restore a Gaussian map into a mapper that already holds {} keyframes and {} "
              "Gaussians, expected a new mapper",
              stats.keyframes, stats.gaussians);
  RGBDS_CHECK(SameCamera(data.camera, mapper->camera()),
              "the Gaussian map was saved with camera {}, the mapper has {}: expected the same",
              Describe(data.camera), Describe(mapper->camera()));
  for (const GaussianKeyframeState& keyframe : data.keyframes) {
    mapper->RestoreKeyframe(keyframe, images(keyframe));
  }
  mapper->RestoreModel(data.model, data.training ? &*data.training : nullptr);
}

}  // namespace rgbds
