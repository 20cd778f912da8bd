//! `flexhil run --driver "PROGRAM ARGS…"`: the driver command as the user typed it, split on
//! whitespace into the program and its arguments (the launcher appends the contract's own
//! `--domain D --config F --out DIR …`, `docs/driver-contract.md`).

/// `--driver ""` (or only blanks): no program to start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("--driver \"\": allowed: a program and its arguments")]
pub struct EmptyDriverCommand;

/// The program and its arguments of a `--driver` command, split on whitespace.
pub fn split(command: &str) -> Result<Vec<String>, EmptyDriverCommand> {
    let words: Vec<String> = command.split_whitespace().map(String::from).collect();
    if words.is_empty() {
        Err(EmptyDriverCommand)
    } else {
        Ok(words)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_is_split_on_whitespace_and_an_empty_one_refused() {
        assert_eq!(
            split("  python3\tdrivers/python/flexhil_driver.py  --x 1 ").unwrap(),
            ["python3", "drivers/python/flexhil_driver.py", "--x", "1"]
        );
        assert_eq!(split(" \t "), Err(EmptyDriverCommand));
        assert!(EmptyDriverCommand.to_string().contains("allowed"));
    }
}
