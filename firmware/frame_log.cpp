#include "firmware/frame_log.hpp"

namespace tcss::firmware {

std::unique_ptr<FrameLog> open_frame_log(const std::string& path,
                                         const std::array<std::string, kBuses>&,
                                         std::string& error) {
  error = "frame logging is not available in this build (" + path + ")";
  return nullptr;
}

}  // namespace tcss::firmware
