//! The contract's event table (`docs/driver-contract.md`) is the code's: every kind the wire
//! defines is a row with its number and name, and no row names a kind the wire lacks.

use flexhil_wire::EventKind;

fn doc_rows() -> Vec<(u32, String, String, String)> {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/driver-contract.md"
    ))
    .unwrap();
    let table = doc
        .split("## Events (`flexhil/events`)")
        .nth(1)
        .expect("the contract has an Events section");
    table
        .lines()
        .skip_while(|l| !l.starts_with("| kind |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let c: Vec<&str> = l.split('|').map(str::trim).collect();
            (
                c[1].parse().unwrap(),
                c[2].trim_matches('`').to_string(),
                c[3].to_string(),
                c[4].to_string(),
            )
        })
        .collect()
}

#[test]
fn the_contracts_event_table_lists_every_kind_of_the_wire_by_number_and_name() {
    let rows = doc_rows();
    let doc: Vec<(u32, &str)> = rows.iter().map(|r| (r.0, r.1.as_str())).collect();
    let wire: Vec<(u32, &str)> = EventKind::NAMES.iter().map(|n| (n.0, n.1)).collect();
    assert_eq!(doc, wire);
}

/// What the table says `DeadlineMiss`, `SafeAction` and `Stopping` carry is what the
/// recording's schema says (`EventKind::NAMES`); the e2e test
/// `hil_lifecycle::the_drive_activates_…` checks the recorded values themselves.
#[test]
fn the_documented_event_values_agree_with_the_recordings_schema() {
    let rows = doc_rows();
    let row = |k: EventKind| rows.iter().find(|r| r.0 == k as u32).unwrap().clone();
    let meaning = |k: EventKind| EventKind::NAMES[k as usize - 1].2;
    assert_eq!(row(EventKind::DeadlineMiss).3, "1 (misses)");
    assert!(meaning(EventKind::DeadlineMiss).ends_with("value: 1, one miss"));
    for k in [EventKind::SafeAction, EventKind::Stopping, EventKind::Ready] {
        assert_eq!(row(k).3, "0");
        assert!(!meaning(k).contains("value"), "{}", meaning(k));
    }
    assert_eq!(row(EventKind::RtRefused).2, "errno");
    assert!(meaning(EventKind::RtRefused).contains("code: errno"));
}

/// The contract's table of the scenario keys a driver honours is the code's
/// (`flexhil_wire::keys::doc_table`): every row, its unit, range and default, in order.
#[test]
fn the_contracts_key_table_is_the_table_of_the_keys_a_driver_honours() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/driver-contract.md"
    ))
    .unwrap();
    let section = doc
        .split("### Scenario keys a driver honours")
        .nth(1)
        .expect("the contract has a section on the scenario keys");
    let table: String = section
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .map(|l| format!("{l}\n"))
        .collect();
    let want = flexhil_wire::keys::doc_table();
    if table != want {
        std::fs::write(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../target/driver-keys.md"),
            &want,
        )
        .unwrap();
    }
    assert_eq!(
        table, want,
        "docs/driver-contract.md's key table differs from flexhil_wire::keys (the wanted \
         table is in target/driver-keys.md)"
    );
}
