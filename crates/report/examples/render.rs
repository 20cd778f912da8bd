//! A benchmark's tables again from its `jitter.json` (after the tables changed, without
//! measuring again): `cargo run -p flexhil-report --example render -- OUT/jitter.json`.

fn main() {
    let path = std::env::args().nth(1).expect("the jitter.json to render");
    let text = std::fs::read_to_string(&path).expect("jitter.json reads");
    let j: flexhil_report::jitter::Jitter =
        serde_json::from_str(&text).expect("a benchmark's result");
    print!("{}", j.markdown());
}
