//! The observation reader of `tdfilter filter`: any bytes as a record file, read as the
//! command reads it (header, the `t, y1, y2` columns, every row). Errors are fine; panics
//! and aborts are findings.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdfilter_cli::csv::Reader;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = Reader::from_reader(std::io::BufReader::new(data), "fuzz.csv") else {
        return;
    };
    let names: Vec<String> = ["t", "y1", "y2"].iter().map(|s| s.to_string()).collect();
    let Ok(cols) = reader.columns(&names) else { return };
    let mut buf = vec![0.0; names.len()];
    while let Ok(true) = reader.next_row(&cols, &mut buf) {}
});
