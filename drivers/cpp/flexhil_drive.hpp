// flexhil_drive.hpp: a C++ face for the driver-host library (flexhil_driver.h). Derive from
// flexhil::Drive, override the hardware methods, and call flexhil::run(argc, argv, drive).
// Header-only; the callbacks are noexcept trampolines (an exception must never cross into the
// library: one thrown on the real-time path ends the process).
#pragma once

#include <cstdint>

#include "flexhil_driver.h"

namespace flexhil {

using Fault = flexhil_fault_t;
using Measurement = flexhil_measurement_t;
using Settings = flexhil_settings_t;

class Drive {
public:
    virtual ~Drive() = default;
    virtual const char *name() const = 0;
    virtual bool configure(const Settings &) { return true; }
    virtual bool activate() = 0;
    // false: the drive faulted (fill `fault`) and did not take the torque
    virtual bool write(const double tau_n_m[2], uint32_t outcome, Fault &fault) = 0;
    // false: the drive faulted (fill `fault`)
    virtual bool read(Measurement &m, Fault &fault) = 0;
    virtual void hold() = 0;
    virtual void safe_stop() = 0;
    virtual void deactivate() { safe_stop(); }
    // false: the fault persists (fill `still`)
    virtual bool reset_fault(Fault &still) { (void)still; return true; }
    // true: the hardware will fault with `f` at its next write or read
    virtual bool inject_fault(const Fault &f) { (void)f; return false; }
};

namespace detail {
inline Drive &self(void *u) { return *static_cast<Drive *>(u); }
}  // namespace detail

// Run `drive` with the process's arguments; returns the exit code for main.
inline int run(int argc, char **argv, Drive &drive) {
    using detail::self;
    flexhil_drive_ops_t ops{};
    ops.abi_version = FLEXHIL_DRIVER_ABI_VERSION;
    ops.name = drive.name();
    ops.user = &drive;
    ops.configure = [](void *u, const flexhil_settings_t *s) noexcept -> int { return self(u).configure(*s) ? 0 : 1; };
    ops.activate = [](void *u) noexcept -> int { return self(u).activate() ? 0 : 1; };
    ops.write = [](void *u, const double t[2], uint32_t o, flexhil_fault_t *f) noexcept -> int { return self(u).write(t, o, *f) ? 0 : 1; };
    ops.read = [](void *u, flexhil_measurement_t *m, flexhil_fault_t *f) noexcept -> int { return self(u).read(*m, *f) ? 0 : 1; };
    ops.hold = [](void *u) noexcept { self(u).hold(); };
    ops.safe_stop = [](void *u) noexcept { self(u).safe_stop(); };
    ops.deactivate = [](void *u) noexcept { self(u).deactivate(); };
    ops.reset_fault = [](void *u, flexhil_fault_t *f) noexcept -> int { return self(u).reset_fault(*f) ? 0 : 1; };
    ops.inject_fault = [](void *u, const flexhil_fault_t *f) noexcept -> int { return self(u).inject_fault(*f) ? 1 : 0; };
    return flexhil_run_driver(argc, argv, &ops);
}

}  // namespace flexhil
