// A flexhil motor driver in C++ (flexhil_drive.hpp over the driver-host library): a mock
// drive of two axes, each with its own current limit and an I^2 t thermal model that trips
// an over-temperature fault if it is driven hard too long, on the rigid arm of
// drivers/c/rigid_arm.h. Everything that is not hardware is the library's.
//
//   make -C drivers/cpp
//   target/release/flexhil run --driver drivers/cpp/flexhil_cpp_drive
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "flexhil_drive.hpp"

extern "C" {
#include "rigid_arm.h"
}

namespace {

// One axis' power stage: saturation and the winding's heating (first order, I^2 t).
struct Axis {
    double limit_n_m = 20.0;
    double heat = 0.0;                   // (N m)^2 s above continuous, decaying
    static constexpr double kContinuousNm = 12.0;
    static constexpr double kTripNm2s = 400.0;
    static constexpr double kCoolingPerS = 0.2;

    // The torque the stage delivers; `saturated` if it had to clip.
    double apply(double tau, double dt, bool &saturated) {
        double t = std::clamp(tau, -limit_n_m, limit_n_m);
        saturated |= t != tau;
        heat = std::max(0.0, heat + (t * t - kContinuousNm * kContinuousNm) * dt - kCoolingPerS * heat * dt);
        return t;
    }
    bool overheated() const { return heat > kTripNm2s; }
};

class CppDrive final : public flexhil::Drive {
public:
    const char *name() const override { return "cpp-drive"; }

    bool configure(const flexhil::Settings &s) override {
        rigid_arm_init(&arm_, s.surface, s.initial_theta1_rad);
        for (int i = 0; i < 2; i++) axes_[i].limit_n_m = s.torque_limit_n_m[i];
        return true;
    }

    bool activate() override {
        last_ns_ = 0;
        return true;
    }

    bool write(const double tau_n_m[2], uint32_t, flexhil::Fault &fault) override {
        if (pending_.code != FLEXHIL_FAULT_NONE && pending_.code != FLEXHIL_FAULT_ENCODER) {
            fault = pending_;
            return false;
        }
        uint64_t now = flexhil_now_ns();
        double dt = last_ns_ ? std::min(0.01, double(now - last_ns_) * 1e-9) : 0.0;
        last_ns_ = now;
        bool saturated = false;
        double tau[2];
        for (int i = 0; i < 2; i++) tau[i] = axes_[i].apply(tau_n_m[i], dt, saturated);
        for (int i = 0; i < 2; i++) {
            if (axes_[i].overheated()) {
                fault = {FLEXHIL_FAULT_OVER_TEMPERATURE, 0x4310};
                return false;
            }
        }
        status_ = saturated ? FLEXHIL_STATUS_TORQUE_SATURATED : 0;
        rigid_arm_step(&arm_, tau, dt);
        return true;
    }

    bool read(flexhil::Measurement &m, flexhil::Fault &fault) override {
        if (pending_.code == FLEXHIL_FAULT_ENCODER) {
            fault = pending_;
            return false;
        }
        std::memcpy(m.theta_rad, arm_.th, sizeof m.theta_rad);
        std::memcpy(m.dtheta_rad_per_s, arm_.dth, sizeof m.dtheta_rad_per_s);
        m.tip_deflection_m = 0.0;
        rigid_arm_tip_force(&arm_, &m.tip_force_axial_n, &m.tip_force_transverse_n);
        m.status = status_;
        return true;
    }

    void hold() override {
        arm_.dth[0] = arm_.dth[1] = 0.0;
        last_ns_ = 0;
        status_ = 0;
    }

    void safe_stop() override { hold(); }

    bool reset_fault(flexhil::Fault &still) override {
        for (const Axis &a : axes_) {
            if (a.overheated()) {  // still hot: the fault persists until it cools
                still = {FLEXHIL_FAULT_OVER_TEMPERATURE, 0x4310};
                return false;
            }
        }
        pending_ = {};
        return true;
    }

    bool inject_fault(const flexhil::Fault &f) override {
        pending_ = f;
        return true;
    }

private:
    rigid_arm_t arm_{};
    std::array<Axis, 2> axes_{};
    uint64_t last_ns_ = 0;
    uint32_t status_ = 0;
    flexhil::Fault pending_{};
};

}  // namespace

int main(int argc, char **argv) {
    static CppDrive drive;
    return flexhil::run(argc, argv, drive);
}
