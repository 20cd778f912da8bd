//! Probe (development only): a scenario's run with the networks' gains every second.
use flexhil_config::Scenario;
use flexhil_control::AnyController;
use flexhil_sim::Simulation;

fn gains(w: &flexhil_control::rnn::Weights, s: [f64; 3]) -> [f64; 4] {
    let mut g = [0.0; 4];
    for j in 0..w.w3.len() {
        for m in 0..3 {
            g[m] += s[m] * w.w3[j].abs() * w.w1[j][m].abs() / (4.0 - w.w2[j].abs());
        }
        g[3] += w.w3[j].abs();
    }
    g
}

fn main() {
    let path = std::env::args().nth(1).unwrap();
    let secs: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(60.0);
    let s = Scenario::load(std::path::Path::new(&path)).unwrap();
    let mut sim = Simulation::new(&s).unwrap();
    let n = (secs / s.timing.control_period_s) as usize;
    let per = (1.0 / s.timing.control_period_s) as usize;
    let scale = s.controller.rnn.input_scale;
    let mut max_n = [0.0f64; 2];
    for k in 0..n {
        let r = sim.tick();
        for i in 0..2 {
            max_n[i] = max_n[i].max(r.telemetry.network_output_n_m[i].abs());
        }
        if (k + 1) % per == 0 || k < 200 && k % 20 == 0 {
            let AnyController::Hybrid(h) = &sim.controller else {
                return;
            };
            let Some(w) = h.weights() else { return };
            let g0 = gains(&w[0], scale);
            let g1 = gains(&w[1], scale);
            println!(
                "a3 [{:.1e} {:.1e}] t {:6.3} fn {:9.3} e1 {:+.2e} N [{:+.2e} {:+.2e}] max [{:.1e} {:.1e}] eps [{:+.1e} {:+.1e}] G1 p{:.2e} v{:.2e} a{:.2e} l1 {:.2e} | G2 p{:.2e} v{:.2e} a{:.2e} l1 {:.2e} wE {:.1e}",
                r.telemetry.learning_rate[0][2], r.telemetry.learning_rate[1][2], r.truth.t_s, r.truth.contact_force_n, r.telemetry.e_rad[0],
                r.telemetry.network_output_n_m[0], r.telemetry.network_output_n_m[1], max_n[0], max_n[1],
                r.telemetry.learning_error_n_m[0], r.telemetry.learning_error_n_m[1],
                g0[0], g0[1], g0[2], g0[3], g1[0], g1[1], g1[2], g1[3], r.truth.tip_deflection_m
            );
            max_n = [0.0; 2];
        }
    }
}
