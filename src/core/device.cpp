// --device parsing with one refusal message for every command.
#include "core/device.h"

#include <torch/cuda.h>

#include "core/error.h"

namespace sensvla {

c10::Device parse_device(const std::string& text, const std::string& option, bool allow_auto) {
  const std::string expected = allow_auto ? "auto, cpu, cuda or cuda:N" : "cpu, cuda or cuda:N";
  if (allow_auto && text == "auto") return torch::cuda::is_available() ? c10::Device(c10::kCUDA, 0) : c10::Device(c10::kCPU);
  if (text == "cpu") return c10::Device(c10::kCPU);
  if (text.rfind("cuda", 0) != 0) throw_bad_input(option + " '" + text + "': expected " + expected);
  int index = 0;
  if (text.size() > 4) {
    const std::string n = text.substr(5);
    const bool digits = text[4] == ':' && !n.empty() && n.size() <= 3 && n.find_first_not_of("0123456789") == std::string::npos;
    if (!digits) throw_bad_input(option + " '" + text + "': expected " + expected);
    index = std::stoi(n);
  }
  if (!torch::cuda::is_available())
    throw_bad_input(option + " '" + text + "': no CUDA device available on this machine");
  const int64_t count = static_cast<int64_t>(torch::cuda::device_count());
  if (index >= count)
    throw_bad_input(option + " '" + text + "': CUDA device " + std::to_string(index) + " requested, " +
                    std::to_string(count) + " available");
  return c10::Device(c10::kCUDA, static_cast<c10::DeviceIndex>(index));
}

}  // namespace sensvla
