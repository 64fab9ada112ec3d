// ROS 2 CDR (OMG XCDR1 with the 4-byte encapsulation header, as rmw_fastrtps
// writes it) on top of eProsima Fast-CDR.
//
// Layout of one serialized message:
//   byte 0     0x00
//   byte 1     0x01 little endian (CDR_LE) / 0x00 big endian (CDR_BE)
//   bytes 2-3  options, 0
//   payload    each primitive aligned to its own size (1, 2, 4, 8) counted
//              from the start of the payload (byte 4); strings are u32 length
//              including the NUL, then the bytes and the NUL; sequences are a
//              u32 element count then the elements; fixed arrays have no count.
//
// Fast-CDR does the alignment, byte swapping and encapsulation. These thin
// wrappers add what it lacks for untrusted input: every failure (a field
// past the end, a bool that is not 0/1, a sequence count larger than the
// remaining bytes could hold) becomes one BadInput error naming the message
// type, the field and the byte offset, and no sequence is allocated before
// its count has been checked against the buffer.
#pragma once

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::io {

class CdrReader {
 public:
  // Reads the encapsulation header; `type` names the message for errors.
  CdrReader(const uint8_t* data, size_t size, const char* type);

  bool big_endian() const { return cdr_.endianness() == eprosima::fastcdr::Cdr::BIG_ENDIANNESS; }
  // Byte offset from the start of the message (encapsulation included).
  size_t offset() const { return cdr_.getSerializedDataLength(); }
  size_t remaining() const { return size_ - offset(); }

  template <class T>
  void read(T& value, const char* field) {
    try {
      cdr_.deserialize(value);
    } catch (const eprosima::fastcdr::exception::Exception& e) {
      fail(field, e.what());
    }
  }
  void read(std::string& value, const char* field);

  // Fixed-size array (no count on the wire).
  template <class T, size_t N>
  void read(std::array<T, N>& values, const char* field) {
    try {
      cdr_.deserializeArray(values.data(), N);
    } catch (const eprosima::fastcdr::exception::Exception& e) {
      fail(field, e.what());
    }
  }

  // Reads a sequence count and checks that `count * min_element_size` bytes
  // can still follow.
  uint32_t sequence_length(const char* field, size_t min_element_size);

  // Sequence of primitives.
  template <class T>
  void read(std::vector<T>& values, const char* field) {
    uint32_t n = sequence_length(field, sizeof(T));
    values.resize(n);
    if (n == 0) return;
    try {
      cdr_.deserializeArray(values.data(), n);
    } catch (const eprosima::fastcdr::exception::Exception& e) {
      fail(field, e.what());
    }
  }
  void read(std::vector<std::string>& values, const char* field);

  [[noreturn]] void fail(const char* field, const std::string& what) const;

 private:
  size_t size_;
  eprosima::fastcdr::FastBuffer buffer_;
  eprosima::fastcdr::Cdr cdr_;
  const char* type_;
};

// Serialises into a zero-filled buffer of fixed capacity. Fast-CDR 1.0
// skips alignment padding without writing it, so a growing Fast-CDR buffer
// would leak stale heap bytes into the padding (files differing run to run);
// a zeroed buffer makes every encoding deterministic. When the capacity is
// too small a write throws eprosima::fastcdr::exception::NotEnoughMemoryException
// and the caller retries with a larger one (see encode() in ros_messages.cpp).
class CdrWriter {
 public:
  // Writes the encapsulation header.
  explicit CdrWriter(bool big_endian = false, size_t capacity = 512);

  template <class T>
  void write(const T& value) {
    cdr_.serialize(value);
  }
  void write(const std::string& value) { cdr_.serialize(value); }
  template <class T, size_t N>
  void write(const std::array<T, N>& values) {
    cdr_.serializeArray(values.data(), N);
  }
  template <class T>
  void write(const std::vector<T>& values) {
    write_sequence_length(values.size());
    if (!values.empty()) cdr_.serializeArray(values.data(), values.size());
  }
  void write(const std::vector<std::string>& values);
  void write_sequence_length(size_t n);

  const uint8_t* data() const { return reinterpret_cast<const uint8_t*>(storage_.data()); }
  size_t size() const { return cdr_.getSerializedDataLength(); }
  // The encoding, moved out of the writer (the writer is spent afterwards).
  std::vector<uint8_t> take() {
    storage_.resize(size());
    return std::move(storage_);
  }

 private:
  std::vector<uint8_t> storage_;  // zero-filled: padding bytes stay 0
  eprosima::fastcdr::FastBuffer buffer_;
  eprosima::fastcdr::Cdr cdr_;
};

}  // namespace sensvla::io
