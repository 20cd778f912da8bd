//! The CSV column names: one table for every file that writes them (`flexhil sim --csv`,
//! `flexhil export`'s channel files and its `ticks.csv`), so that one quantity has one name
//! wherever it appears. Units are the SI ones of the samples (rad, rad/s, m, N, N·m, J, s).

/// Time since the start of the run, s.
pub const T: &str = "t";
/// Joint angles `θ1, θ2` and velocities `θ̇1, θ̇2`.
pub const JOINTS: [&str; 4] = ["theta1", "theta2", "dtheta1", "dtheta2"];
/// The applied joint torques over the interval.
pub const TORQUE: [&str; 2] = ["tau1", "tau2"];
/// The torques the controller commanded.
pub const TORQUE_COMMANDED: [&str; 2] = ["tau1_cmd", "tau2_cmd"];
/// The torques the drive applied over the interval before the sample (the truth channel).
pub const TORQUE_LAST: [&str; 2] = ["tau1_last", "tau2_last"];
/// The tip's position in the plane.
pub const TIP_XY: [&str; 2] = ["tip_x", "tip_y"];
/// The tip deflection `w_E` of link 2.
pub const TIP_DEFLECTION: &str = "tip_deflection";
/// The surface's reaction, the constraint value `Ω`, the energy `T + V`.
pub const CONTACT: [&str; 3] = ["contact_force", "constraint", "energy"];
/// The tip force sensor's axial and transverse readings.
pub const MEASURED_TIP_FORCE: [&str; 2] = ["meas_tip_force_axial", "meas_tip_force_transverse"];
/// The law's joint errors.
pub const JOINT_ERRORS: [&str; 2] = ["e1", "e2"];
/// `f_d − f_n` from the force sensor's estimate.
pub const FORCE_ERROR: &str = "force_error_est";
/// The networks' outputs `N1, N2`.
pub const NETWORKS: [&str; 2] = ["nn1", "nn2"];
/// The drive's status word.
pub const STATUS: &str = "status";

/// The modal coordinates and their rates of `n_modes` modes: `q1 … qn, dq1 … dqn`.
pub fn modal(n_modes: usize) -> Vec<String> {
    (1..=n_modes)
        .map(|i| format!("q{i}"))
        .chain((1..=n_modes).map(|i| format!("dq{i}")))
        .collect()
}

/// The columns of `flexhil sim --csv` (and of `flexhil export`'s `ticks.csv`), in order.
pub fn trace(n_modes: usize) -> Vec<String> {
    let mut h = strings(&[&[T], &JOINTS]);
    h.extend(modal(n_modes));
    h.extend(strings(&[
        &TORQUE,
        &TORQUE_COMMANDED,
        &TIP_XY,
        &[TIP_DEFLECTION],
        &CONTACT,
        &MEASURED_TIP_FORCE,
        &JOINT_ERRORS,
        &[FORCE_ERROR],
        &NETWORKS,
        &[STATUS],
    ]));
    h
}

/// The names of `groups`, one after the other.
pub fn strings(groups: &[&[&str]]) -> Vec<String> {
    groups
        .iter()
        .flat_map(|g| g.iter().map(|s| s.to_string()))
        .collect()
}
