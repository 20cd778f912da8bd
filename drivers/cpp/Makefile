# The C++ example driver against the driver-host library (static: no LD_LIBRARY_PATH needed).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
LIB := $(ROOT)/target/release/libflexhil_driver_c.a
CXXFLAGS ?= -O2 -std=c++17 -Wall -Wextra -Werror
INC := -I$(ROOT)/crates/wire/include -I$(ROOT)/crates/driver-c/include -I$(ROOT)/drivers/c

flexhil_cpp_drive: flexhil_cpp_drive.cpp flexhil_drive.hpp lib
	$(CXX) $(CXXFLAGS) $(INC) -o $@ $< $(LIB) -lpthread -ldl -lm -lrt

# the library, rebuilt by cargo when its sources changed. The whole workspace, as the README's
# `cargo build --release` builds it: `-p flexhil-driver-c` alone would resolve its dependencies'
# features apart from the workspace's and rebuild some 60 crates; this way it is a no-op after the
# README's build (and builds the binaries too on a fresh clone)
lib:
	cd $(ROOT) && cargo build --release

clean:
	rm -f flexhil_cpp_drive
.PHONY: clean lib
