# The C example driver against the driver-host library (static: no LD_LIBRARY_PATH needed).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
LIB := $(ROOT)/target/release/libflexhil_driver_c.a
CFLAGS ?= -O2 -std=c11 -Wall -Wextra -Werror
INC := -I$(ROOT)/crates/wire/include -I$(ROOT)/crates/driver-c/include

flexhil_c_drive: flexhil_c_drive.c rigid_arm.h lib
	$(CC) $(CFLAGS) $(INC) -o $@ $< $(LIB) -lpthread -ldl -lm -lrt

# the library, rebuilt by cargo when its sources changed (a no-op otherwise)
lib:
	cd $(ROOT) && cargo build --release -p flexhil-driver-c

clean:
	rm -f flexhil_c_drive
.PHONY: clean lib
