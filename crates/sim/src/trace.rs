//! The per-tick CSV trace: one header row, one row per control tick, SI units.

use crate::Row;
use std::fmt::Write as _;
use std::io::Write;

/// Writes [`Row`]s as CSV.
pub struct CsvTrace<W: Write> {
    out: csv::Writer<W>,
    n_modes: usize,
    field: String,
}

impl<W: Write> CsvTrace<W> {
    /// A trace for a plant of `n_modes` modes; writes the header at once.
    pub fn new(w: W, n_modes: usize) -> csv::Result<Self> {
        let mut out = csv::Writer::from_writer(w);
        let h = crate::columns::trace(n_modes);
        out.write_record(&h)?;
        Ok(CsvTrace {
            out,
            n_modes,
            field: String::new(),
        })
    }

    fn num(&mut self, x: f64) -> csv::Result<()> {
        self.field.clear();
        let _ = write!(self.field, "{x}");
        self.out.write_field(&self.field)
    }

    /// Append one row.
    pub fn write(&mut self, r: &Row) -> csv::Result<()> {
        let t = &r.truth;
        let n = self.n_modes;
        let mut v: [f64; 5] = [0.0; 5];
        v[0] = t.t_s;
        v[1..3].copy_from_slice(&t.theta_rad);
        v[3..5].copy_from_slice(&t.dtheta_rad_per_s);
        for x in v {
            self.num(x)?;
        }
        for x in t.q_m[..n].iter().chain(&t.dq_m_per_s[..n]) {
            self.num(*x)?;
        }
        for x in [
            r.applied_tau_n_m[0],
            r.applied_tau_n_m[1],
            r.tau_n_m[0],
            r.tau_n_m[1],
            t.tip_xy_m[0],
            t.tip_xy_m[1],
            t.tip_deflection_m,
            t.contact_force_n,
            t.constraint_m,
            t.energy_j,
            r.measurement.tip_force_axial_n,
            r.measurement.tip_force_transverse_n,
            r.telemetry.e_rad[0],
            r.telemetry.e_rad[1],
            r.telemetry.force_error_n,
            r.telemetry.network_output_n_m[0],
            r.telemetry.network_output_n_m[1],
        ] {
            self.num(x)?;
        }
        self.field.clear();
        let _ = write!(self.field, "{}", r.measurement.status);
        self.out.write_field(&self.field)?;
        self.out.write_record(None::<&[u8]>)
    }

    /// Flush to the underlying writer.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
