//! `flexhil report`: the run folder checked (a damaged recording said), the report drawn,
//! the files written listed.

use crate::{report, Report, ReportError};
use std::path::Path;

impl ReportError {
    /// 2 when the folder is no readable run, 1 when drawing or writing failed.
    pub fn exit_code(&self) -> u8 {
        match self {
            ReportError::Run(_) => 2,
            _ => 1,
        }
    }
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Report {}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.markdown.display())?;
        for p in &self.figures {
            write!(f, "\n{}", p.display())?;
        }
        Ok(())
    }
}

/// The report of the run in `dir` into `out` (default: `dir`); `drawing()` is called once the
/// folder is found a run, before the (long) reading and drawing.
pub fn report_run(
    dir: &Path,
    out: Option<&Path>,
    drawing: impl FnOnce(),
) -> Result<Report, ReportError> {
    flexhil_runfolder::opened::check_recording(dir)?;
    drawing();
    report(dir, out)
}
