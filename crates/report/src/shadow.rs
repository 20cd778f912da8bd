//! The shadow plant's panels: per field, the drive's measurement against the model's
//! prediction, and the residual (measured − predicted) with its bound, along the run. From the
//! recorded `flexhil/shadow` channel; a run recorded without the shadow is replayed through it
//! (the same predictor, `flexhil_shadow::replay`).

use crate::plot::{self, Unit};
use flexhil_runfolder::Run;
use flexhil_shadow::{Field, ShadowSummary};
use flexhil_wire::{service, SensorSample, ShadowSample};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The panels' size, pixels.
pub const SIZE: (u32, u32) = (1500, 2100);

/// The shadow of a run: its predictions and their summary; `replayed` when the run was
/// recorded without the shadow.
pub struct Shadowed {
    /// The predictions, in order.
    pub predictions: Vec<ShadowSample>,
    /// Their summary (`shadow.json`, or the replay's).
    pub summary: ShadowSummary,
    /// Made by replaying the recording, not recorded live.
    pub replayed: bool,
}

/// The run's shadow: recorded, or replayed (`None`: nothing to predict, e.g. an offline run).
pub fn of(run: &Run) -> Option<Shadowed> {
    let recorded: Vec<ShadowSample> =
        flexhil_runfolder::recording::read(&run.recording, service::SHADOW)
            .ok()?
            .into_iter()
            .map(|(_, x)| x)
            .collect();
    let file = run.dir.join(flexhil_rt::run_files::SHADOW);
    let summary: Option<ShadowSummary> = std::fs::read_to_string(file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    if let (false, Some(summary)) = (recorded.is_empty(), summary) {
        return Some(Shadowed {
            predictions: recorded,
            summary,
            replayed: false,
        });
    }
    let answers = flexhil_shadow::replay::answers(&run.command);
    let (sh, predictions) =
        flexhil_shadow::replay::replay(&run.scenario, &run.sensor, &answers).ok()?;
    if predictions.is_empty() {
        return None;
    }
    Some(Shadowed {
        summary: sh.summary(run.scenario.shadow.horizon_s),
        predictions,
        replayed: true,
    })
}

/// Draw the panels into `out` and write their section of the report into `md`; returns the
/// files written.
pub fn section(
    md: &mut String,
    run: &Run,
    sh: &Shadowed,
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    let _ = writeln!(md, "\n## The model beside the drive\n");
    let how = if sh.replayed {
        "replayed from the recording (the run had no shadow): the scenario's model fed each recorded torque"
    } else {
        "the shadow plant of the run (`flexhil run --shadow`): the scenario's model fed each torque the drive applied"
    };
    let _ = writeln!(
        md,
        "{how}, re-anchored on the measurement every {} s; residual = measured − predicted.\n\n| field | unit | rms | max | max at (s) | bound | samples over |\n|---|---|---|---|---|---|---|",
        sh.summary.horizon_s
    );
    let sig = flexhil_shadow::stats::sig;
    for f in &sh.summary.fields {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.3} | {} | {} |",
            f.label,
            f.unit,
            sig(f.rms),
            sig(f.max_abs),
            f.max_at_s,
            if f.bound > 0.0 {
                sig(f.bound)
            } else {
                "–".into()
            },
            f.over_bound
        );
    }
    for g in &sh.summary.signature {
        let c = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:+.2}"));
        let _ = writeln!(
            md,
            "\nJoint {}: the rate residual at {} horizon ends correlates {} with the angle travelled and {} with the rate gained: {}.",
            g.joint,
            g.horizons,
            c(g.with_angle_change),
            c(g.with_rate_change),
            g.reading()
        );
    }
    for l in sh.summary.faults() {
        let _ = writeln!(md, "\n**Fault:** {l}.");
    }
    let by_seq: HashMap<u64, &SensorSample> = run.sensor.iter().map(|s| (s.seq, s)).collect();
    let title = "Measured against the model, and the residual";
    let stem = flexhil_runfolder::files::SHADOW_PICTURE;
    plot::both(out, stem, SIZE, &panels(title, sh, &by_seq, run))?;
    let _ = writeln!(
        md,
        "\n![measured against the model]({stem}.png)\n\n[SVG]({stem}.svg). Left: measured (purple, as in the control panels) and predicted by the model (grey); right: the residual (green), its bound dashed red. Each quantity has one unit in every report (angles in rad, their residuals in µrad; rates in rad/s, residuals in µrad/s; deflection in µm; forces in N, residuals in mN); a residual that is exactly zero throughout is said so, not drawn."
    );
    Ok(vec![
        out.join(format!("{stem}.png")),
        out.join(format!("{stem}.svg")),
    ])
}

/// The axis units of a field and of its residual (one prefix per quantity in every report).
fn unit_of(f: Field) -> (Unit, Unit) {
    match f.unit() {
        "rad" => (Unit::Rad, Unit::MicroRad),
        "rad/s" => (Unit::RadPerSecond, Unit::MicroRadPerSecond),
        "m" => (Unit::MicroMetre, Unit::MicroMetre),
        _ => (Unit::Newton, Unit::MilliNewton),
    }
}

/// The shadow's figure: for each field (the tip deflection where it was measured), the
/// measured against the model's prediction and the residual against its bound.
fn panels<'a>(
    title: &'a str,
    sh: &Shadowed,
    by_seq: &HashMap<u64, &SensorSample>,
    run: &Run,
) -> plot::ShadowPanels<'a> {
    let p = &sh.predictions;
    let fields = Field::ALL
        .into_iter()
        .filter(|f| *f != Field::TipDeflection || sh.summary.deflection_measured)
        .map(|f| plot::ShadowField {
            label: f.label().to_string(),
            unit: unit_of(f).0,
            residual_unit: unit_of(f).1,
            measured: p
                .iter()
                .map(|x| {
                    by_seq
                        .get(&x.predicts_seq)
                        .map_or(f64::NAN, |s| f.measured(s))
                })
                .collect(),
            predicted: p.iter().map(|x| f.predicted(x)).collect(),
            residual: p.iter().map(|x| f.residual(x)).collect(),
            bound: f.bound(&run.scenario.shadow.valid),
        })
        .collect();
    plot::ShadowPanels {
        title,
        t_s: p.iter().map(|x| x.t_s).collect(),
        fields,
    }
}
