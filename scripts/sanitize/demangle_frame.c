/* Preloaded into the Python suite under AddressSanitizer (Makefile, `sanitize-*-asan`).

   LeakSanitizer records an allocation's stack with the frame-pointer unwinder, and libstdc++ is
   built without frame pointers: a name that __cxa_demangle returns is recorded as allocated in
   "libstdc++.so+0x..." and nothing else, so the report cannot say whose name it is and no
   suppression can tell a library's cache of names (boost.python keeps every name it demangles
   for the life of the process) from a leak. This wrapper hands the caller a copy allocated here,
   in a function with a frame pointer, so the caller's frame is recorded too and the report (or
   a suppression) names it. The result is the same string in a malloc'd block the caller frees
   with free(), as the ABI specifies; a caller's own buffer is passed through untouched. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef char* (*demangle_fn)(const char*, char*, size_t*, int*);

__attribute__((noinline)) char* __cxa_demangle(const char* mangled, char* buffer, size_t* length,
                                               int* status) {
  static demangle_fn next;
  if (next == NULL) next = (demangle_fn)dlsym(RTLD_NEXT, "__cxa_demangle");
  if (next == NULL) {
    if (status != NULL) *status = -1; /* the ABI's "memory allocation failure" */
    return NULL;
  }
  char* name = next(mangled, buffer, length, status);
  if (buffer != NULL || name == NULL) return name;
  size_t size = strlen(name) + 1;
  char* copy = malloc(size);
  if (copy != NULL) {
    memcpy(copy, name, size);
    if (length != NULL) *length = size;
  }
  free(name);
  if (copy == NULL && status != NULL) *status = -1;
  return copy;
}
