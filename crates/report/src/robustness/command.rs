//! `flexhil robustness`: the map's cells run (all, or its corners) in a scratch folder, the
//! map written (`robustness.md`, `robustness.png`), the table and the count of failing cells
//! said, exit code 3 when a cell fails.

use crate::robustness::{corners, run, Map, MapError, Select};
use crate::sweep::SweepError;
use std::path::{Path, PathBuf};

/// `flexhil robustness`'s flags.
#[derive(Debug, Clone)]
pub struct MapRequest {
    /// `--spec`.
    pub spec: PathBuf,
    /// `--out`.
    pub out: PathBuf,
    /// `--jobs` (default: every core).
    pub jobs: Option<usize>,
    /// `--corners`: only each axis's extremes.
    pub corners: bool,
}

/// Why no map was written.
#[derive(Debug, thiserror::Error)]
pub enum MapCommandError {
    /// The map failed or its spec was refused.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The scratch folder of the runs could not be made (exit code 1).
    #[error("making a folder for the map's runs: {0}")]
    Work(std::io::Error),
}

impl MapCommandError {
    /// 2 when the spec, a point or a folder of it was refused, else 1.
    pub fn exit_code(&self) -> u8 {
        match self {
            MapCommandError::Map(
                MapError::Shape(_)
                | MapError::Sweep(
                    SweepError::Spec { .. } | SweepError::Point { .. } | SweepError::Io { .. },
                ),
            ) => 2,
            _ => 1,
        }
    }
}

/// The map written and where.
#[derive(Debug, Clone)]
pub struct Mapped {
    /// The map.
    pub map: Map,
    /// Its folder.
    pub out: PathBuf,
}

impl flexhil_rt::Outcome for Mapped {
    /// 3 when a cell fails, else 0.
    fn exit_code(&self) -> u8 {
        if self.map.failing().is_empty() {
            0
        } else {
            3
        }
    }
}

impl std::fmt::Display for Mapped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}{} cells, {} failing; {}",
            self.map.table(),
            self.map.cells.len(),
            self.map.failing().len(),
            self.out.join("robustness.md").display()
        )
    }
}

/// `--spec`'s default, relative to the folder the command runs in.
pub const DEFAULT_SPEC: &str = "config/sweeps/robustness.toml";

/// The spec to read: `spec` as given; the default one, when it is not in the current folder,
/// from the checkout this binary was built in (its scenarios are files beside it), so that the
/// command works from any folder while the checkout is there.
pub fn spec_path(spec: &Path) -> PathBuf {
    if spec == Path::new(DEFAULT_SPEC) && !spec.is_file() {
        let checkout = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        return checkout.join(DEFAULT_SPEC);
    }
    spec.to_path_buf()
}

/// Run the map as `r` says (`progress(done, total)` after each cell) and write it.
pub fn robustness(
    r: &MapRequest,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Mapped, MapCommandError> {
    let r = &MapRequest {
        spec: spec_path(&r.spec),
        ..r.clone()
    };
    let select: Box<Select> = if r.corners {
        Box::new(corners(&r.spec)?)
    } else {
        Box::new(|_: &[String]| true)
    };
    let jobs = crate::sweep::command::jobs_or_cores(r.jobs);
    let work = tempfile::Builder::new()
        .prefix("flexhil-robustness-")
        .tempdir()
        .map_err(MapCommandError::Work)?;
    let map = run(&r.spec, work.path(), jobs, &*select, progress)?;
    let mut command = String::from("flexhil robustness");
    if r.spec.file_stem().and_then(|s| s.to_str()) != Some("robustness") {
        command.push_str(&format!(" --spec {}", r.spec.display()));
    }
    command.push_str(&format!(" --out {}", r.out.display()));
    if r.corners {
        command.push_str(" --corners");
    }
    map.write(&r.out, &command, crate::robustness::about::about(&r.spec))?;
    Ok(Mapped {
        map,
        out: r.out.clone(),
    })
}
