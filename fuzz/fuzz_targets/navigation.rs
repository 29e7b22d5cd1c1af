//! The navigation reader and its interpolation on any bytes: errors, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use registration_recording::NavTrack;
use registration_recording::csvio::{NavReader, decoded};

fuzz_target!(|data: &[u8]| {
    let Ok((bytes, _)) = decoded(Box::new(std::io::Cursor::new(data.to_vec()))) else {
        return;
    };
    let Ok(mut reader) = NavReader::from_reader(bytes, "fuzz.csv") else {
        return;
    };
    let mut times = Vec::new();
    let Ok(mut track) = NavTrack::new(
        "fuzz.csv",
        Box::new(move || {
            let f = reader.next_fix()?;
            Ok(f)
        }),
    ) else {
        return;
    };
    // Positions at a few times inside and around the track.
    for k in 0..64 {
        times.push(f64::from(k) * 0.5 - 1.0);
    }
    for t in times {
        let _ = track.at(t, "plots.csv", 1);
    }
});
