# The compiler flags of the project's C and C++, defined once. Included by
# mk/c.mk, firmware/firmware.mk and tests/fuzz/fuzz.mk (all run from the
# repository's root). host/CMakeLists.txt mirrors them for the camera's C and
# the C++ it compiles into the native module; mk/check_flags.py, run by
# `make test`, fails when the mirror and this file differ.
#
# C: C99 without GNU extensions, so the camera's code stays portable C; the
# POSIX level is stated once instead of per file. C++: C++17 without GNU
# extensions (camera_libcamera.cpp, host/native).
DC_C_STD := -std=c99
DC_C_WARNINGS := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes
DC_C_DEFINES := -D_POSIX_C_SOURCE=200809L
DC_CXX_STD := -std=c++17
DC_CXX_WARNINGS := -Wall -Wextra -Werror

DC_CFLAGS := $(DC_C_STD) $(DC_C_WARNINGS) -I. $(DC_C_DEFINES)
DC_CXXFLAGS := $(DC_CXX_STD) $(DC_CXX_WARNINGS) -I.
