//! The control panels of a run: the paper's four (joint errors, contact force with its
//! reference, tip deflection), each joint's angle against its reference, the force error
//! scaled after the start, and the torque of each joint, from its ground truth, its measurements and another run of the same scenario.

use super::axes::{tick_label, Unit};
use super::colour;
use super::legend::Stroke;
use super::panels::{Figure, Line, Panel};
use crate::series::{Episode, Measured, Trace};

/// What the control figure shows of a run: its ground truth, its measurements, an offline
/// twin; any may be absent.
#[derive(Debug, Clone, Copy, Default)]
pub struct Control<'a> {
    /// The run's ground truth (an emulated drive), and its legend text.
    pub truth: Option<(&'a Trace, &'a str)>,
    /// The run's measurements and commands.
    pub measured: Option<&'a Measured>,
    /// Another run of the same scenario (the offline simulator, a baseline law) and its text.
    pub other: Option<(&'a Trace, &'a str)>,
    /// The figures' window start, s (the force error is scaled from it).
    pub from_s: f64,
    /// The drive's torque limits, N·m.
    pub torque_limit_n_m: [f64; 2],
}

/// Labels of the measured series.
pub const MEASURED: &str = "measured (the sensors as the controller saw them; torque: commanded)";
/// Label of the references (`ν1d`, `Ψ(ν1d)`, `f_d`): one key for lines drawn alike.
pub const REFERENCE: &str = "reference (named in each panel's title)";
/// Label of the applied torque rebuilt from a real drive's outcome codes.
pub const APPLIED: &str = "the arm: torque applied (from the drive's outcome codes)";

/// The control panels of a run: the paper's four (joint errors, contact force with its
/// reference, tip deflection), the force error scaled after the start, and the torque of
/// each joint (commanded, applied, the limit).
pub fn control_rows(c: &Control, episodes: &[Episode]) -> Vec<Vec<Panel>> {
    let t_end = c.t_end_s();
    let [e1, e2] = c.joint_errors();
    vec![
        vec![c.angle(0), e1],
        vec![c.angle(1), e2],
        vec![c.contact_force(), c.force_error(episodes)],
        vec![c.deflection()],
        vec![c.torque(0, t_end), c.torque(1, t_end)],
    ]
}

/// A force held at its set-point to better than this share of it draws a flat line on the
/// axis from 0 that a start-up needs: the panel says it in words, its error is drawn beside.
const FLAT_FORCE_SHARE: f64 = 1e-3;

/// The series a panel draws of a run's ground truth.
type Pick = fn(&Trace) -> Vec<f64>;
/// The same series of its measurements: their times and values.
type PickMeasured = fn(&Measured) -> (&[f64], Vec<f64>);

impl Control<'_> {
    /// One series of every run shown: the other run (grey), the ground truth (blue), the
    /// measured (purple, dotted over the truth it may equal: both stay visible).
    fn lines(&self, pick: Pick, pick_m: Option<PickMeasured>) -> Vec<Line> {
        let mut v = Vec::new();
        if let Some((o, label)) = self.other {
            v.push(Line::new(
                colour::OTHER,
                Stroke::Solid,
                label,
                &o.t_s,
                &pick(o),
            ));
        }
        if let Some((t, label)) = self.truth {
            v.push(Line::new(
                colour::ARM,
                Stroke::Solid,
                label,
                &t.t_s,
                &pick(t),
            ));
        }
        if let (Some(m), Some(f)) = (self.measured, pick_m) {
            let (t, y) = f(m);
            let stroke = if self.truth.is_some() {
                Stroke::Dotted
            } else {
                Stroke::Solid
            };
            v.push(Line::new(colour::CONTROLLER, stroke, MEASURED, t, &y));
        }
        v
    }

    /// The last time any series reaches, s (at least 1 ms).
    fn t_end_s(&self) -> f64 {
        [
            self.truth.and_then(|t| t.0.t_s.last().copied()),
            self.measured.and_then(|m| m.t_s.last().copied()),
            self.other.and_then(|o| o.0.t_s.last().copied()),
        ]
        .into_iter()
        .flatten()
        .fold(1e-3, f64::max)
    }

    /// Joint `j`'s angle against its reference (`ν1d` for `θ1`, `Ψ(ν1d)` for `θ2`, the
    /// paper's eq. (13)): the trajectory the errors beside it are taken from.
    fn angle(&self, j: usize) -> Panel {
        let pick: [Pick; 2] = [|t| t.theta_rad[0].clone(), |t| t.theta_rad[1].clone()];
        let pick_m: [PickMeasured; 2] = [
            |m| (&m.t_s, m.theta_rad[0].clone()),
            |m| (&m.t_s, m.theta_rad[1].clone()),
        ];
        let mut v = self.lines(pick[j], Some(pick_m[j]));
        let r = self
            .measured
            .map(|m| (m.t_s.clone(), m.reference_rad[j].clone()))
            .or(self
                .truth
                .map(|t| (t.0.t_s.clone(), t.0.reference_rad[j].clone())))
            .or(self
                .other
                .map(|o| (o.0.t_s.clone(), o.0.reference_rad[j].clone())));
        let (name, reference) = [("θ1", "ν1d"), ("θ2", "Ψ(ν1d)")][j];
        if let Some((t, y)) = r {
            v.push(Line::new(
                colour::REFERENCE,
                Stroke::Dashed,
                REFERENCE,
                &t,
                &y,
            ));
        }
        let title = format!(
            "Joint {} angle  {name} and its reference {reference}",
            j + 1
        );
        Panel::plain(&title, name, Unit::Rad, v)
    }

    /// The paper's joint errors `e1`, `e2`.
    fn joint_errors(&self) -> [Panel; 2] {
        [
            Panel::plain(
                "Joint 1 error  e1 = ν1d − θ1",
                "e1",
                Unit::MicroRad,
                self.lines(|t| t.e1_rad.clone(), Some(|m| (&m.t_s, m.e1_rad.clone()))),
            ),
            Panel::plain(
                "Joint 2 error  e2 = Ψ(ν1d) − θ2",
                "e2",
                Unit::MicroRad,
                self.lines(|t| t.e2_rad.clone(), Some(|m| (&m.t_s, m.e2_rad.clone()))),
            ),
        ]
    }

    /// The contact force `f_n` and its reference `f_d` (dashed black, from the first run that
    /// has it).
    fn contact_force(&self) -> Panel {
        let mut force = self.lines(|t| t.f_n.clone(), Some(|m| (&m.t_s, m.f_n.clone())));
        let f_d = self
            .truth
            .map(|t| (t.0.t_s.clone(), t.0.f_d.clone()))
            .or(self.measured.map(|m| (m.t_s.clone(), m.f_d.clone())))
            .or(self.other.map(|o| (o.0.t_s.clone(), o.0.f_d.clone())));
        if let Some((t, y)) = f_d {
            force.push(Line::new(
                colour::REFERENCE,
                Stroke::Dashed,
                REFERENCE,
                &t,
                &y,
            ));
        }
        let mut p = Panel::plain(
            "Contact force  f_n and its reference f_d",
            "f_n",
            Unit::Newton,
            force,
        );
        p.note = self.flat_force_note();
        p
    }

    /// In words, when every source held the force at its reference to [`FLAT_FORCE_SHARE`]
    /// from the figures' window on: `f_n = 10.000 N throughout …`.
    fn flat_force_note(&self) -> Option<String> {
        let mut worst: f64 = 0.0;
        let mut f_d = f64::NAN;
        let mut check = |t: &[f64], f_n: &[f64], d: &[f64]| {
            for ((t, n), d) in t.iter().zip(f_n).zip(d) {
                if *t >= self.from_s {
                    worst = worst.max((d - n).abs() / d.abs().max(1e-9));
                    f_d = *d;
                }
            }
        };
        if let Some((t, _)) = self.truth {
            check(&t.t_s, &t.f_n, &t.f_d);
        }
        if let Some(m) = self.measured {
            check(&m.t_s, &m.f_n, &m.f_d);
        }
        if let Some((o, _)) = self.other {
            check(&o.t_s, &o.f_n, &o.f_d);
        }
        (worst.is_finite() && worst < FLAT_FORCE_SHARE && f_d.is_finite()).then(|| {
            format!(
                "From t = {} s on, f_n stays at its reference f_d = {} N to within {} % \
                 (a flat line at this scale): the force error beside shows its variation, in mN.",
                crate::secs(self.from_s),
                tick_label(f_d, f_d.abs() / 100.0),
                tick_label(worst * 100.0, worst * 10.0)
            )
        })
    }

    /// The force error `f_d − f_n`, scaled to its values after the start and outside the
    /// episodes.
    fn force_error(&self, episodes: &[Episode]) -> Panel {
        Panel {
            title: "Force error  f_d − f_n".into(),
            symbol: "f_d − f_n".into(),
            unit: Unit::MilliNewton,
            lines: self.lines(|t| t.force_error_n(), Some(|m| (&m.t_s, m.force_error_n()))),
            focus_from_s: Some(self.from_s),
            // an episode and the 50 ms after it: the loop not closed, then settling
            exclude_s: episodes.iter().map(|e| (e.from_s, e.to_s + 0.05)).collect(),
            note: None,
        }
    }

    /// The tip deflection `w_E`.
    fn deflection(&self) -> Panel {
        Panel::plain(
            "Tip deflection  w_E",
            "w_E",
            Unit::MicroMetre,
            self.lines(|t| t.w_e_m.clone(), Some(|m| (&m.w_t_s, m.w_e_m.clone()))),
        )
    }

    /// Joint `j`'s torque: the other run's and the arm's applied (the truth's, else rebuilt
    /// from a real drive's outcome codes), the commanded, and the limit when it is near.
    fn torque(&self, j: usize, t_end_s: f64) -> Panel {
        let mut v = self.torque_lines(j);
        let lim = self.torque_limit_n_m[j];
        // the limit only when the torque comes near it: otherwise it flattens the panel
        let peak = v
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1.abs()))
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max);
        let near = peak > 0.5 * lim;
        if near {
            for s in [1.0, -1.0] {
                v.push(Line::constant(
                    colour::LIMIT,
                    Stroke::Dashed,
                    "torque limit",
                    s * lim,
                    (0.0, t_end_s),
                ));
            }
        }
        let title = format!(
            "Joint {} torque  τ{}  (limit ±{} N·m{})",
            j + 1,
            j + 1,
            tick_label(lim, lim),
            if near { "" } else { ", off the scale" }
        );
        Panel::plain(&title, &format!("τ{}", j + 1), Unit::NewtonMetre, v)
    }

    /// Joint `j`'s torques: the other run's, the arm's applied (the truth's, else rebuilt from
    /// a real drive's outcome codes) and the commanded.
    fn torque_lines(&self, j: usize) -> Vec<Line> {
        let mut v = Vec::new();
        let solid = |c, label, t: &[f64], y: &[f64]| Line::new(c, Stroke::Solid, label, t, y);
        if let Some((o, label)) = self.other {
            v.push(solid(colour::OTHER, label, &o.t_s, &o.tau_applied_n_m[j]));
        }
        match (self.truth, self.measured) {
            (Some((t, label)), _) => {
                v.push(solid(colour::ARM, label, &t.t_s, &t.tau_applied_n_m[j]))
            }
            (None, Some(m)) => v.push(solid(
                colour::ARM,
                APPLIED,
                &m.applied_t_s,
                &m.tau_applied_n_m[j],
            )),
            _ => {}
        }
        if let Some(m) = self.measured {
            v.push(Line::new(
                colour::CONTROLLER,
                Stroke::Dotted,
                MEASURED,
                &m.cmd_t_s,
                &m.tau_cmd_n_m[j],
            ));
        }
        v
    }
}

impl<'a> Figure<'a> {
    /// The control figure of [`control_rows`], the episodes shaded.
    pub fn control(title: &'a str, c: &Control, episodes: &'a [Episode]) -> Figure<'a> {
        Figure {
            title,
            rows: control_rows(c, episodes),
            episodes,
        }
    }

    /// The paper's panels of `run` (blue, labelled) beside `other` (grey: a HIL run's offline
    /// twin, or the PID baseline of the paper's Fig. 4), with the torques each applied.
    pub fn panels(
        title: &'a str,
        run: (&Trace, &str),
        other: Option<(&Trace, &str)>,
        from_s: f64,
        torque_limit_n_m: [f64; 2],
    ) -> Figure<'a> {
        let c = Control {
            truth: Some(run),
            measured: None,
            other,
            from_s,
            torque_limit_n_m,
        };
        Figure::control(title, &c, &[])
    }
}
