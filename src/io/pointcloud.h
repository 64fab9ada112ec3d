// Generic access to sensor_msgs/PointCloud2 data of any layout.
//
// A cloud is `height` rows of `row_step` bytes; point (r, c) starts at byte
// r * row_step + c * point_step, and field f of it at + f.offset, holding
// f.count values of f.datatype (1 INT8, 2 UINT8, 3 INT16, 4 UINT16, 5 INT32,
// 6 UINT32, 7 FLOAT32, 8 FLOAT64) in the byte order given by is_bigendian.
// Points are numbered row-major: i = r * width + c. Padding between fields,
// points or rows is allowed and skipped.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/ros_messages.h"

namespace sensvla::io {

// Size in bytes of a PointField datatype; 0 for an unknown code.
size_t point_field_size(uint8_t datatype);

class PointCloudView {
 public:
  // Validates the layout against the data and throws BadInput naming the
  // field (or row_step / data) that does not fit. The cloud must outlive the view.
  explicit PointCloudView(const msg::PointCloud2& cloud);

  size_t size() const { return static_cast<size_t>(cloud_->width) * cloud_->height; }
  // Index into cloud.fields, or -1.
  int field_index(const std::string& name) const;
  // Like field_index but throws BadInput when the field is missing.
  int require_field(const std::string& name) const;
  // Element `element` of field `field` of point `point`, converted to double.
  double get(size_t point, int field, uint32_t element = 0) const;
  // Element 0 of `field` for every point, converted to float (out: size()).
  void read_floats(int field, float* out) const;

 private:
  const uint8_t* point_ptr(size_t point) const;
  const msg::PointCloud2* cloud_;
};

struct PointFieldSpec {
  std::string name;
  uint8_t datatype = msg::PointField::FLOAT32;
  uint32_t count = 1;
};

// A cloud of `width` x `height` zeroed points with the fields packed in order
// (no padding), e.g. {x, y, z, intensity, t: FLOAT32; ring: UINT16} (SPEC §2).
msg::PointCloud2 make_point_cloud(const std::vector<PointFieldSpec>& fields, uint32_t width, uint32_t height = 1,
                                  bool big_endian = false);
// Stores `value` (converted to the field's datatype) into point `point`.
void set_point_field(msg::PointCloud2& cloud, size_t point, int field, double value, uint32_t element = 0);

}  // namespace sensvla::io
