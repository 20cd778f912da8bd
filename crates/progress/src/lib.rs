//! The command line's progress bars: one style for every long command (`sim --out`,
//! `compare`, `bench`, `bench jitter`, `reproduce`, `robustness`, `sweep`), on stderr and
//! hidden when stderr is no terminal, so that piped output stays the result alone.
#![deny(missing_docs)]

pub use indicatif::ProgressBar;

/// A bar counting `total` `unit`s (`"ticks"`, `"runs"`, `"points"`; empty: bare counts)
/// labelled `what`, with the time elapsed and left.
pub fn bar(total: u64, what: &str, unit: &str) -> ProgressBar {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let bar = ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:30}}] {{pos}}/{{len}}{unit}, {{elapsed}} elapsed, {{eta}} left"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// A spinner labelled `what`, for a step whose length is unknown; it turns once [`spin`]
/// starts it (after what the step prints first).
pub fn spinner(what: &str) -> ProgressBar {
    ProgressBar::new_spinner().with_message(what.to_string())
}

/// Start a [`spinner`] turning.
pub fn spin(s: &ProgressBar) {
    s.enable_steady_tick(std::time::Duration::from_millis(120));
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_bar_counts_its_total() {
        let b = super::bar(10, "sim", "ticks");
        b.set_position(4);
        assert_eq!((b.position(), b.length()), (4, Some(10)));
        b.finish_and_clear();
    }
}
