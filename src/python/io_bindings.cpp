// sensvla.io.read_mcap: every message of an MCAP file (or of the named
// topics), log-time order, decoded by the project's CDR codecs
// (io/ros_messages.h decode_to_json) into plain Python values. A message's
// byte payload (the `data` field of images, clouds, strings of bytes) comes
// back as `bytes`, not as a list of ints. Damage the reader recovers from is
// listed in the result's "problems" (offset, message), as `sensvla inspect`
// reports it; a file that is no MCAP raises ValueError.
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "python/bindings.h"

namespace sensvla::python {
namespace {

bool is_byte_array(const nlohmann::json& j) {
  if (!j.is_array() || j.empty()) return false;
  for (const auto& v : j)
    if (!v.is_number_unsigned() || v.get<uint64_t>() > 255) return false;
  return true;
}

py::object to_python(const nlohmann::json& j, const std::string& key = "") {
  switch (j.type()) {
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_python(it.value(), it.key());
      return d;
    }
    case nlohmann::json::value_t::array: {
      if (key == "data" && is_byte_array(j)) {
        std::string bytes;
        bytes.reserve(j.size());
        for (const auto& v : j) bytes.push_back(static_cast<char>(v.get<uint64_t>()));
        return py::bytes(bytes);
      }
      py::list l;
      for (const auto& v : j) l.append(to_python(v));
      return l;
    }
    case nlohmann::json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    default: return py::none();
  }
}

py::dict read_mcap(const std::string& path, const std::vector<std::string>& topics, uint64_t start_ns,
                   uint64_t end_ns) {
  auto reader = io::McapReader::open(path);
  io::ReadOptions options;
  options.topics = topics;
  options.start_time = start_ns;
  options.end_time = end_ns;
  py::list messages;
  reader->read_messages(options, [&](const io::MessageView& m) {
    py::dict d;
    d["topic"] = m.channel->topic;
    d["log_time_ns"] = m.log_time;
    d["publish_time_ns"] = m.publish_time;
    const std::string type = m.schema ? m.schema->name : "";
    d["type"] = type;
    d["message"] = to_python(io::decode_to_json(type, m.data, m.size));
    messages.append(d);
  });
  py::list problems;
  for (const auto& p : reader->problems()) problems.append(py::make_tuple(p.offset, p.message));
  py::dict out;
  out["messages"] = messages;
  out["problems"] = problems;
  return out;
}

}  // namespace

void bind_io(py::module_& m) {
  m.def("read_mcap", &read_mcap, py::arg("path"), py::arg("topics") = std::vector<std::string>{},
        py::arg("start_ns") = 0, py::arg("end_ns") = std::numeric_limits<uint64_t>::max());
}

}  // namespace sensvla::python
