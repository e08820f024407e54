#include "rgbds/gaussian/gaussian_model.h"

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

TEST(GaussianModel, DegreeZeroHasNoHigherBands) {
  GaussianModel model(0);
  model.Append(10);
  EXPECT_EQ(model.size(), 10u);
  EXPECT_TRUE(model.sh_rest.empty());
  EXPECT_EQ(model.sh_dc.size(), 30u);
  GaussianModel degree3(3);
  degree3.Append(2);
  EXPECT_EQ(degree3.sh_coefficients(), 16);
  EXPECT_EQ(degree3.sh_rest.size(), 2u * 3 * 15);
}

TEST(GaussianModel, AppendAndCompactKeepOrderWithoutReallocating) {
  GaussianModel model(1, 100);
  model.Reserve(100);
  const float* positions = model.position_x.data();
  model.Append(5);
  for (std::size_t i = 0; i < 5; ++i) {
    model.position_x[i] = static_cast<float>(i);
    model.sh_rest[(3 * i + 2) * 3 + 1] = 10.0f + i;
    model.anchor_keyframe[i] = static_cast<std::uint32_t>(100 + i);
  }
  model.Compact({true, false, true, false, true});
  ASSERT_EQ(model.size(), 3u);
  EXPECT_EQ(model.position_x, (std::vector<float>{0, 2, 4}));
  EXPECT_EQ(model.anchor_keyframe, (std::vector<std::uint32_t>{100, 102, 104}));
  EXPECT_EQ(model.sh_rest[(3 * 1 + 2) * 3 + 1], 12.0f);
  EXPECT_EQ(model.sh_rest.size(), 3u * 3 * 3);
  model.Append(90);
  EXPECT_EQ(model.position_x.data(), positions);  // still within the reserved capacity
  EXPECT_THROW(model.Append(10), Error);          // 93 + 10 > 100
  EXPECT_THROW(model.Compact({true}), Error);
  EXPECT_THROW(GaussianModel(4), Error);
}

}  // namespace
}  // namespace rgbds
