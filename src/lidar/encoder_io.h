// The encoder's weight-name table, its strict safetensors loader and writer,
// and the content hash that keys cached BEV maps.
//
// On disk an encoder is a directory holding encoder.safetensors (every
// table entry, float32; BatchNorm running statistics included) and
// config.json (the whole sensvla config as config_to_json writes it; the
// encoder reads its lidar section). The names are OpenPCDet's state-dict
// keys, so an OpenPCDet PointPillars checkpoint converted to safetensors
// loads too; its other tensors (dense head ...) are listed as unused.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"
#include "lidar/encoder.h"

namespace sensvla::lidar {

struct EncoderWeight {
  std::string name;
  std::vector<int64_t> shape;
  bool optional = false;  // BatchNorm's num_batches_tracked: absent is fine
};

// Every parameter and buffer of PointPillarsEncoder(config), in module order.
std::vector<EncoderWeight> encoder_weight_table(const LidarConfig& config);

struct EncoderLoadReport {
  int64_t tensors = 0;
  std::vector<std::string> unused;  // in the file, not in the table
  std::vector<std::string> absent_optional;
};

// Copies every table entry from `path` (a .safetensors file) into `encoder`.
// Strict: a missing required tensor, a shape other than the table's or a
// non-float tensor is a BadInput naming the file and key with both shapes.
EncoderLoadReport load_encoder_weights(PointPillarsEncoderImpl& encoder, const std::string& path);

// Writes <dir>/encoder.safetensors and <dir>/config.json, each atomically
// (creates dir). `config` is the full config; its lidar section must be the
// encoder's.
void save_encoder(const PointPillarsEncoderImpl& encoder, const Config& config, const std::string& dir);

struct LoadedEncoder {
  Config config;
  PointPillarsEncoder encoder{nullptr};
  EncoderLoadReport report;
  std::string weights_hash;
};

// Reads <dir>/config.json and <dir>/encoder.safetensors; frozen unless told otherwise.
LoadedEncoder load_encoder(const std::string& dir, bool frozen = true);

// SHA-256 (hex) over every table entry's name, shape and float32 bytes, in
// table order: equal for equal weights whatever the device or file layout.
std::string encoder_weights_hash(const PointPillarsEncoderImpl& encoder);

}  // namespace sensvla::lidar
