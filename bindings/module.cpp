#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "registry.hpp"

namespace hexguide::bindings {
namespace {

std::vector<std::pair<std::string, Binder>>& binders() {
  static std::vector<std::pair<std::string, Binder>> registered;
  return registered;
}

}  // namespace

int register_binder(const char* name, Binder binder) {
  binders().emplace_back(name, binder);
  return 0;
}

void bind_all(pybind11::module_& module) {
  auto sorted = binders();
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& lhs, const auto& rhs) { return lhs.first < rhs.first; });
  for (const auto& [name, binder] : sorted) {
    binder(module);
  }
}

}  // namespace hexguide::bindings

PYBIND11_MODULE(_core, module) {
  module.doc() = "C++ kernels of hexguide (private; use the hexguide package).";
#ifdef HEXGUIDE_WITH_PCL
  module.attr("with_pcl") = true;
#else
  module.attr("with_pcl") = false;
#endif
  hexguide::bindings::bind_all(module);
}
