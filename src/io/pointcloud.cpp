// PointCloud2 field access: layout validation once per cloud, then cheap
// per-value loads with byte swapping when the cloud's order is not the host's
// (little endian).
#include "io/pointcloud.h"

#include <cstring>

#include "core/error.h"

namespace sensvla::io {
namespace {

template <class T>
T load(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) {
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

template <class T>
void store(uint8_t* p, T v, bool swap) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (swap) {
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  std::memcpy(p, b, sizeof(T));
}

double load_value(const uint8_t* p, uint8_t datatype, bool swap) {
  switch (datatype) {
    case msg::PointField::INT8: return static_cast<int8_t>(*p);
    case msg::PointField::UINT8: return *p;
    case msg::PointField::INT16: return load<int16_t>(p, swap);
    case msg::PointField::UINT16: return load<uint16_t>(p, swap);
    case msg::PointField::INT32: return load<int32_t>(p, swap);
    case msg::PointField::UINT32: return load<uint32_t>(p, swap);
    case msg::PointField::FLOAT32: return load<float>(p, swap);
    case msg::PointField::FLOAT64: return load<double>(p, swap);
    default: return 0;  // excluded by the constructor's validation
  }
}

}  // namespace

size_t point_field_size(uint8_t datatype) {
  static const size_t sizes[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
  return datatype < 9 ? sizes[datatype] : 0;
}

PointCloudView::PointCloudView(const msg::PointCloud2& cloud) : cloud_(&cloud) {
  for (const auto& f : cloud.fields) {
    const size_t size = point_field_size(f.datatype);
    if (size == 0) {
      throw_bad_input("PointCloud2 field '" + f.name + "': datatype " + std::to_string(f.datatype) +
                      " is not 1..8");
    }
    if (static_cast<uint64_t>(f.offset) + static_cast<uint64_t>(size) * f.count > cloud.point_step) {
      throw_bad_input("PointCloud2 field '" + f.name + "': offset " + std::to_string(f.offset) + " + " +
                      std::to_string(f.count) + " x " + std::to_string(size) + " bytes exceeds point_step " +
                      std::to_string(cloud.point_step));
    }
  }
  if (cloud.height > 0 && cloud.width > 0) {
    if (static_cast<uint64_t>(cloud.width) * cloud.point_step > cloud.row_step) {
      throw_bad_input("PointCloud2 row_step " + std::to_string(cloud.row_step) + " is less than width " +
                      std::to_string(cloud.width) + " x point_step " + std::to_string(cloud.point_step));
    }
    // The last row needs only width * point_step bytes (padding may be cut).
    uint64_t need = static_cast<uint64_t>(cloud.height - 1) * cloud.row_step +
                    static_cast<uint64_t>(cloud.width) * cloud.point_step;
    if (need > cloud.data.size()) {
      throw_bad_input("PointCloud2 data holds " + std::to_string(cloud.data.size()) + " bytes, layout needs " +
                      std::to_string(need));
    }
  }
}

int PointCloudView::field_index(const std::string& name) const {
  for (size_t i = 0; i < cloud_->fields.size(); ++i) {
    if (cloud_->fields[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int PointCloudView::require_field(const std::string& name) const {
  int i = field_index(name);
  if (i < 0) throw_bad_input("PointCloud2 has no field '" + name + "'");
  return i;
}

const uint8_t* PointCloudView::point_ptr(size_t point) const {
  const size_t row = point / cloud_->width, col = point % cloud_->width;
  return cloud_->data.data() + row * cloud_->row_step + col * cloud_->point_step;
}

double PointCloudView::get(size_t point, int field, uint32_t element) const {
  if (point >= size()) throw_bad_input("PointCloud2 point " + std::to_string(point) + " of " + std::to_string(size()));
  if (field < 0 || static_cast<size_t>(field) >= cloud_->fields.size()) throw_bad_input("PointCloud2: no field index " + std::to_string(field));
  const msg::PointField& f = cloud_->fields[field];
  if (element >= f.count) throw_bad_input("PointCloud2 field '" + f.name + "' has " + std::to_string(f.count) + " elements");
  const uint8_t* p = point_ptr(point) + f.offset + element * point_field_size(f.datatype);
  return load_value(p, f.datatype, cloud_->is_bigendian);
}

void PointCloudView::read_floats(int field, float* out) const {
  if (field < 0 || static_cast<size_t>(field) >= cloud_->fields.size()) throw_bad_input("PointCloud2: no field index " + std::to_string(field));
  const msg::PointField& f = cloud_->fields[field];
  const size_t n = size();
  if (f.datatype == msg::PointField::FLOAT32 && !cloud_->is_bigendian) {
    // The common case (SPEC §2 clouds): a strided float copy.
    for (size_t i = 0; i < n; ++i) std::memcpy(out + i, point_ptr(i) + f.offset, 4);
    return;
  }
  for (size_t i = 0; i < n; ++i) out[i] = static_cast<float>(load_value(point_ptr(i) + f.offset, f.datatype, cloud_->is_bigendian));
}

msg::PointCloud2 make_point_cloud(const std::vector<PointFieldSpec>& fields, uint32_t width, uint32_t height,
                                  bool big_endian) {
  msg::PointCloud2 cloud;
  uint32_t offset = 0;
  for (const auto& spec : fields) {
    const size_t size = point_field_size(spec.datatype);
    if (size == 0) throw_bad_input("PointCloud2 field '" + spec.name + "': datatype " + std::to_string(spec.datatype) + " is not 1..8");
    cloud.fields.push_back({spec.name, offset, spec.datatype, spec.count});
    offset += static_cast<uint32_t>(size * spec.count);
  }
  cloud.width = width;
  cloud.height = height;
  cloud.point_step = offset;
  cloud.row_step = offset * width;
  cloud.is_bigendian = big_endian;
  cloud.data.assign(static_cast<size_t>(cloud.row_step) * height, 0);
  return cloud;
}

void set_point_field(msg::PointCloud2& cloud, size_t point, int field, double value, uint32_t element) {
  PointCloudView view(cloud);  // validates point, field and element below
  view.get(point, field, element);
  const msg::PointField& f = cloud.fields[field];
  const size_t row = point / cloud.width, col = point % cloud.width;
  uint8_t* p = cloud.data.data() + row * cloud.row_step + col * cloud.point_step + f.offset +
               element * point_field_size(f.datatype);
  const bool swap = cloud.is_bigendian;
  switch (f.datatype) {
    case msg::PointField::INT8: *p = static_cast<uint8_t>(static_cast<int8_t>(value)); break;
    case msg::PointField::UINT8: *p = static_cast<uint8_t>(value); break;
    case msg::PointField::INT16: store(p, static_cast<int16_t>(value), swap); break;
    case msg::PointField::UINT16: store(p, static_cast<uint16_t>(value), swap); break;
    case msg::PointField::INT32: store(p, static_cast<int32_t>(value), swap); break;
    case msg::PointField::UINT32: store(p, static_cast<uint32_t>(value), swap); break;
    case msg::PointField::FLOAT32: store(p, static_cast<float>(value), swap); break;
    case msg::PointField::FLOAT64: store(p, value, swap); break;
  }
}

}  // namespace sensvla::io
