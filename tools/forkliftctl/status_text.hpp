#pragma once
// `forkliftctl status` for people: the daemon's status JSON as a few aligned lines.
#include <nlohmann/json.hpp>
#include <string>

namespace forkliftctl {

std::string status_text(const nlohmann::json& status);

}  // namespace forkliftctl
