#include "tlsbim/common/error.hpp"

namespace tlsbim {
namespace {

class CommonCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "tlsbim"; }
  std::string message(int value) const override {
    switch (static_cast<Errc>(value)) {
      case Errc::invalid_argument: return "invalid argument";
      case Errc::io_error: return "input/output error";
      case Errc::parse_error: return "parse error";
      case Errc::invalid_data: return "invalid data";
      case Errc::not_found: return "not found";
    }
    return "unknown tlsbim error";
  }
};

}  // namespace

const std::error_category& common_category() noexcept {
  static const CommonCategory category;
  return category;
}

std::error_code make_error_code(Errc e) noexcept { return {static_cast<int>(e), common_category()}; }

}  // namespace tlsbim
