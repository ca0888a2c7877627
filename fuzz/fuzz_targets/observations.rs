//! The observation reader of `tdfilter filter`: any bytes as a record file, read as the
//! command reads it (header, the `t, y1, y2` columns with missing cells, every row). Errors are fine; panics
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
    // the y columns as `filter` reads them: empty, NA or NaN cells are missing values
    while let Ok(true) = reader.next_row_with_missing(&cols, &mut buf, 1) {}
});
