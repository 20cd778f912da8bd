//! The networks of the paper's law as the controller recorded them: each joint's network
//! output `N_i` (the torque it adds), its learning error `ε_i`, and its learning rates
//! `α1, α2, α3` (the paper's eqs. (21)–(26)), against time.

use super::axes::Unit;
use super::colour::{self, Rgb};
use super::legend::Stroke;
use super::panels::{Figure, Line, Panel};
use crate::series::{Episode, Measured};

/// The colours of the three learning rates of a network (the same in both joints' panels).
const ALPHA: [Rgb; 3] = [Rgb(140, 86, 75), Rgb(255, 127, 14), Rgb(44, 160, 44)];

/// The rows: the outputs `N1`, `N2`; the learning errors `ε1`, `ε2`; each network's learning
/// rates. A flat series (a rate that does not adapt) is said in words by its panel.
pub fn network_rows(m: &Measured) -> Vec<Vec<Panel>> {
    let line =
        |label: &str, y: &[f64]| Line::new(colour::CONTROLLER, Stroke::Solid, label, &m.t_s, y);
    let outputs = (0..2)
        .map(|j| {
            let n = format!("N{}", j + 1);
            Panel::plain(
                format!("Joint {} network output  {n}", j + 1),
                &n,
                Unit::MilliNewtonMetre,
                vec![line("recorded by the controller", &m.nn_n_m[j])],
            )
        })
        .collect();
    let errors = (0..2)
        .map(|j| {
            let e = format!("ε{}", j + 1);
            Panel::plain(
                format!("Joint {} learning error  {e}", j + 1),
                &e,
                Unit::MilliNewtonMetre,
                vec![line("recorded by the controller", &m.learning_error_n_m[j])],
            )
        })
        .collect();
    let rates = (0..2)
        .map(|j| {
            let lines = (0..3)
                .map(|a| {
                    let label = format!("α{}", a + 1);
                    Line::new(
                        ALPHA[a],
                        Stroke::Solid,
                        &label,
                        &m.t_s,
                        &m.learning_rate[3 * j + a],
                    )
                })
                .collect();
            Panel::plain(
                format!("Joint {} learning rates  α1, α2, α3", j + 1),
                "α",
                Unit::Number,
                lines,
            )
        })
        .collect();
    vec![outputs, errors, rates]
}

impl<'a> Figure<'a> {
    /// The networks' figure of a run's telemetry, the episodes shaded.
    pub fn networks(title: &'a str, m: &Measured, episodes: &'a [Episode]) -> Figure<'a> {
        Figure {
            title,
            rows: network_rows(m),
            episodes,
        }
    }
}
