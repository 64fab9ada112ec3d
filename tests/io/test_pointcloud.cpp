// PointCloud2 generic field access: every datatype, both byte orders,
// padded points and rows, and layout validation.
#include <gtest/gtest.h>

#include <cstring>

#include "core/error.h"
#include "io/pointcloud.h"

namespace sensvla::io {
namespace {

TEST(PointCloud, EveryDatatypeRoundTripsInBothByteOrders) {
  const double values[9] = {0, -100, 200, -30000, 60000, -2000000000, 4000000000.0, 1.5f, -2.25e100};
  for (bool be : {false, true}) {
    std::vector<PointFieldSpec> specs;
    for (uint8_t t = 1; t <= 8; ++t) specs.push_back({"f" + std::to_string(t), t, 2});
    msg::PointCloud2 c = make_point_cloud(specs, 3, 2, be);
    EXPECT_EQ(c.point_step, 2u * (1 + 1 + 2 + 2 + 4 + 4 + 4 + 8));
    for (size_t p = 0; p < 6; ++p) {
      for (int f = 0; f < 8; ++f) set_point_field(c, p, f, values[f + 1], 1);
    }
    PointCloudView view(c);
    EXPECT_EQ(view.size(), 6u);
    for (size_t p = 0; p < 6; ++p) {
      for (int f = 0; f < 8; ++f) {
        EXPECT_EQ(view.get(p, f, 1), values[f + 1]) << "datatype " << f + 1 << (be ? " BE" : " LE");
        EXPECT_EQ(view.get(p, f, 0), 0.0);
      }
    }
  }
}

TEST(PointCloud, BigEndianBytesAreSwappedOnDisk) {
  msg::PointCloud2 c = make_point_cloud({{"v", msg::PointField::UINT32}}, 1, 1, true);
  set_point_field(c, 0, 0, 0x01020304);
  EXPECT_EQ(c.data, (std::vector<uint8_t>{1, 2, 3, 4}));
  c.is_bigendian = false;
  EXPECT_EQ(PointCloudView(c).get(0, 0), 0x04030201);
}

TEST(PointCloud, PaddedPointsAndRowsAreAddressedByStep) {
  // Two rows of two points; each point is x (float32 at 4) in a 12-byte step,
  // each row 32 bytes (8 bytes of row padding), like a driver's organised cloud.
  msg::PointCloud2 c;
  c.height = 2;
  c.width = 2;
  c.point_step = 12;
  c.row_step = 32;
  c.fields = {{"x", 4, msg::PointField::FLOAT32, 1}};
  c.data.assign(32 + 24, 0xEE);
  float xs[4] = {1, 2, 3, 4};
  size_t at[4] = {4, 16, 36, 48};
  for (int i = 0; i < 4; ++i) std::memcpy(c.data.data() + at[i], &xs[i], 4);
  PointCloudView view(c);
  float out[4];
  view.read_floats(view.require_field("x"), out);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(out[i], xs[i]);
    EXPECT_EQ(view.get(i, 0), xs[i]);
  }
  EXPECT_EQ(view.field_index("y"), -1);
  EXPECT_THROW(view.require_field("y"), Error);
}

TEST(PointCloud, LayoutErrorsNameTheField) {
  msg::PointCloud2 c = make_point_cloud({{"x"}, {"ring", msg::PointField::UINT16}}, 4);
  c.fields[1].offset = 5;  // 5 + 2 > point_step 6
  try {
    PointCloudView v(c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'ring'"), std::string::npos) << e.what();
  }
  c = make_point_cloud({{"x"}}, 4);
  c.fields[0].datatype = 9;
  EXPECT_THROW(PointCloudView{c}, Error);
  c = make_point_cloud({{"x"}}, 4);
  c.data.resize(15);
  EXPECT_THROW(PointCloudView{c}, Error);
  c = make_point_cloud({{"x"}}, 4);
  c.row_step = 12;
  EXPECT_THROW(PointCloudView{c}, Error);
  c = make_point_cloud({{"x"}}, 4);
  EXPECT_NO_THROW(PointCloudView{c});
}

}  // namespace
}  // namespace sensvla::io
