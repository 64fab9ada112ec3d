// Checks on serialized ROS 2 payloads (encapsulation + CDR body) received
// from the wire or read from a recording, and the in-place header restamp
// the bridge uses to put a recording on today's clock.
//
// A payload is accepted when it is at most `max_size` bytes and decodes as
// its type with our own codecs (io/ros_messages.h, io/runtime_messages.h):
// those already refuse a header that is not CDR_LE/CDR_BE (XCDR2 and
// parameter lists are not ROS 2 messages), a field past the end, a bool
// that is not 0/1, and a sequence count the remaining bytes cannot hold
// (before allocating). Bytes after the message are allowed: rmw
// implementations pad a payload to 4 bytes and record the padding in the
// option bytes, and ROS 2 readers ignore what follows. A type we have no
// codec for is checked for its encapsulation header only.
//
// Each check object decodes into its own message (decode_into), so after the
// largest message has been seen a check allocates nothing. Not thread-safe:
// one check per reader. Torch-free and Fast DDS-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace sensvla::dds {

class PayloadCheck {
 public:
  virtual ~PayloadCheck() = default;
  // Throws BadInput naming the type, field and offset when the payload is not
  // a well-formed message of the type.
  virtual void check(const uint8_t* data, size_t size) = 0;
  // True when the type has a codec (a full check), false for the header-only check.
  virtual bool full() const = 0;
};

// The check for ROS type `ros_type` ("sensor_msgs/msg/Imu").
std::unique_ptr<PayloadCheck> make_payload_check(const std::string& ros_type);

// Checks a payload received from the wire and returns the length of the
// message in it, dropping the 0-3 bytes of alignment padding the wire adds
// (RTPS carries payloads in multiples of 4 bytes):
//  - marked padding (XTypes: the two low bits of the option bytes count
//    the padding, as Cyclone DDS writes it) is removed and the bits cleared
//    in `data`;
//  - unmarked padding (Fast DDS pads with zeros and leaves the options 0, as
//    ROS 2's rmw_fastrtps sends) is found by the decode: the shortest of
//    size-3..size whose cut bytes are zero and which still decodes is the
//    message (a decoder reads exactly its message, so the result is
//    unambiguous); unknown types keep their padding.
// So a received sample is exactly io::encode()'s bytes of its message.
// Throws BadInput when the payload is malformed. `check` may be null (no
// validation: only marked padding is removed).
size_t check_received(PayloadCheck* check, uint8_t* data, size_t size);

// Types whose full check exists: every SPEC §2 type, DiagnosticArray, Path.
bool has_codec(const std::string& ros_type);

// Does a message of this type start with a std_msgs/Header (so its stamp
// lies at bytes 4..11 of the payload)? True for every SPEC §2 type but
// TFMessage (stamps inside its transforms) and String (no stamp).
bool starts_with_header(const std::string& ros_type);

// Adds `delta_ns` to the header stamp of a payload whose type starts with a
// header (bytes 4..11: int32 sec, uint32 nanosec, in the payload's byte
// order); every other byte is kept. BadInput when the payload is too short,
// its encapsulation is not CDR, or the new stamp is negative or past 2^31 s.
void add_to_header_stamp(uint8_t* data, size_t size, int64_t delta_ns);

// The header stamp (ns) of such a payload; BadInput as above.
int64_t header_stamp_ns(const uint8_t* data, size_t size);

}  // namespace sensvla::dds
