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

/// Run `body` with a [`bar`] labelled `what` counting `unit`s, handed to it as the
/// `(done, total)` callback that moves it (the total may be learnt on the way); the bar is
/// cleared before `body`'s result comes back to be printed.
pub fn with_bar<K: TryInto<u64>, R>(
    what: &str,
    unit: &str,
    body: impl FnOnce(&(dyn Fn(K, K) + Sync)) -> R,
) -> R {
    with_labelled_bar(what, unit, |p, _| body(&|done, total| p(done, total, "")))
}

/// [`with_bar`] whose callback also says what is under way (`(done, total, what)`, shown as
/// the bar's label when not empty), and with a second callback printing a line of the
/// result on stdout above the bar (a table's rows as they come).
pub fn with_labelled_bar<K: TryInto<u64>, R>(
    what: &str,
    unit: &str,
    body: impl FnOnce(&(dyn Fn(K, K, &str) + Sync), &dyn Fn(&str)) -> R,
) -> R {
    let b = bar(0, what, unit);
    let progress = |done: K, total: K, now: &str| {
        b.set_length(total.try_into().unwrap_or(u64::MAX));
        b.set_position(done.try_into().unwrap_or(u64::MAX));
        if !now.is_empty() {
            b.set_message(now.to_string());
        }
    };
    let print = |line: &str| {
        b.suspend(|| {
            use std::io::Write as _;
            // a closed stdout loses the line, not the command
            let _ = writeln!(std::io::stdout(), "{line}");
        })
    };
    let r = body(&progress, &print);
    b.finish_and_clear();
    r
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
