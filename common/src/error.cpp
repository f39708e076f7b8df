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

std::string printable(std::string_view text, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (out.size() >= max) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      if (i + 1 < text.size()) out += "; ";
    } else if (c == '\r' || c == '\t') {
      out += ' ';
    } else {
      out += c >= 0x20 && c < 0x7F ? static_cast<char>(c) : '?';
    }
  }
  return out;
}

}  // namespace tlsbim
