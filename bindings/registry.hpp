// Each bindings/*.cpp file registers the function that binds its concern; module.cpp calls
// them all. A new concern is a new file, with no shared list to edit.
#pragma once

#include <pybind11/pybind11.h>

namespace hexguide::bindings {

using Binder = void (*)(pybind11::module_&);

// Returns a dummy value so registration can run during static initialisation.
int register_binder(const char* name, Binder binder);

// Binds every registered concern, in name order so the module is the same on every build.
void bind_all(pybind11::module_& module);

}  // namespace hexguide::bindings

#define HEXGUIDE_REGISTER_BINDINGS(name, binder)         \
  static const int hexguide_binder_registration_##name = \
      ::hexguide::bindings::register_binder(#name, binder)
