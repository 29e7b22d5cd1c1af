//! The plot reader on any bytes (gzip-compressed or not): errors, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use registration_recording::csvio::{PlotReader, decoded};

fuzz_target!(|data: &[u8]| {
    let Ok((bytes, _)) = decoded(Box::new(std::io::Cursor::new(data.to_vec()))) else {
        return;
    };
    let Ok(mut reader) = PlotReader::from_reader(bytes, "fuzz.csv") else {
        return;
    };
    while let Ok(Some(_)) = reader.next_plot() {}
});
