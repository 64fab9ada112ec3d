// Out-of-line parts of the CDR wrappers: construction (encapsulation), the
// string paths and the error message.
#include "io/cdr.h"

#include <algorithm>

#include "core/error.h"

namespace sensvla::io {

namespace fcdr = eprosima::fastcdr;

CdrReader::CdrReader(const uint8_t* data, size_t size, const char* type)
    // FastBuffer wants a mutable pointer; the reader never writes through it.
    : size_(size),
      buffer_(const_cast<char*>(reinterpret_cast<const char*>(data)), size),
      cdr_(buffer_, fcdr::Cdr::DEFAULT_ENDIAN, fcdr::Cdr::DDS_CDR),
      type_(type) {
  if (size < 4) fail("encapsulation", "message of " + std::to_string(size) + " bytes has no 4-byte CDR header");
  if (data[0] != 0 || data[1] > 1) {
    fail("encapsulation", "expected CDR_BE (00 00) or CDR_LE (00 01), found " + std::to_string(data[0]) + " " +
                              std::to_string(data[1]) + " (XCDR2 and parameter lists are not ROS 2 messages)");
  }
  try {
    cdr_.read_encapsulation();
  } catch (const fcdr::exception::Exception& e) {
    fail("encapsulation", e.what());
  }
}

void CdrReader::fail(const char* field, const std::string& what) const {
  throw_bad_input(std::string("CDR ") + type_ + ": field '" + field + "' at offset " +
                  std::to_string(cdr_.getSerializedDataLength()) + " of " + std::to_string(size_) + ": " + what);
}

void CdrReader::read(std::string& value, const char* field) {
  try {
    cdr_.deserialize(value);
  } catch (const fcdr::exception::Exception& e) {
    fail(field, e.what());
  }
}

uint32_t CdrReader::sequence_length(const char* field, size_t min_element_size) {
  uint32_t n = 0;
  read(n, field);
  if (min_element_size > 0 && n > remaining() / min_element_size) {
    fail(field, "sequence of " + std::to_string(n) + " elements of at least " + std::to_string(min_element_size) +
                    " bytes, only " + std::to_string(remaining()) + " bytes remain");
  }
  return n;
}

void CdrReader::read(std::vector<std::string>& values, const char* field) {
  uint32_t n = sequence_length(field, 4);  // each string has at least its length
  values.resize(n);
  for (auto& v : values) read(v, field);
}

CdrWriter::CdrWriter(bool big_endian, size_t capacity)
    : storage_(std::max<size_t>(capacity, 16), 0),
      buffer_(reinterpret_cast<char*>(storage_.data()), storage_.size()),
      cdr_(buffer_, big_endian ? fcdr::Cdr::BIG_ENDIANNESS : fcdr::Cdr::LITTLE_ENDIANNESS, fcdr::Cdr::DDS_CDR) {
  cdr_.serialize_encapsulation();
}

void CdrWriter::write_sequence_length(size_t n) {
  if (n > UINT32_MAX) throw_bad_input("CDR sequence of " + std::to_string(n) + " elements exceeds the u32 count");
  cdr_.serialize(static_cast<uint32_t>(n));
}

void CdrWriter::write(const std::vector<std::string>& values) {
  write_sequence_length(values.size());
  for (const auto& v : values) cdr_.serialize(v);
}

}  // namespace sensvla::io
