#include "intercept/prediction/drag_model.hpp"

#include <charconv>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {
namespace {

double parse_number(const std::string& text, const std::string& whole) {
  double value = 0.0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  const auto result = std::from_chars(first, last, value);
  if (text.empty() || result.ec != std::errc() || result.ptr != last || !std::isfinite(value)) {
    throw Error("drag model '" + whole + "': '" + text + "' is not a finite number");
  }
  return value;
}

}  // namespace

DragModel DragModel::parse(const std::string& text) {
  DragModel model;
  if (text == "morrison") {
    model = morrison();
  } else if (text.rfind("cd=", 0) == 0) {
    model = constant_cd(parse_number(text.substr(3), text));
  } else if (text.rfind("k=", 0) == 0) {
    model = direct_k(parse_number(text.substr(2), text));
  } else {
    throw Error("unknown drag model '" + text + "' (expected morrison, cd=V or k=V)");
  }
  model.validate();
  return model;
}

std::string DragModel::to_string() const {
  std::ostringstream out;
  switch (kind) {
    case Kind::kMorrison:
      return "morrison";
    case Kind::kConstantCd:
      out << "cd=" << cd;
      break;
    case Kind::kDirectK:
      out << "k=" << k_per_m;
      break;
  }
  return out.str();
}

void DragModel::validate() const {
  if (kind == Kind::kConstantCd && !(std::isfinite(cd) && cd >= 0.0)) {
    std::ostringstream msg;
    msg << "drag cd must be finite and >= 0, got " << cd;
    throw Error(msg.str());
  }
  if (kind == Kind::kDirectK && !(std::isfinite(k_per_m) && k_per_m >= 0.0)) {
    std::ostringstream msg;
    msg << "drag k must be finite and >= 0 [1/m], got " << k_per_m;
    throw Error(msg.str());
  }
}

}  // namespace intercept::prediction
