//! The scenario loader on any bytes: errors, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use registration_sim::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = registration_recording::text::utf8_text(data.to_vec()) else {
        return;
    };
    match Scenario::from_toml_str(&text, "fuzz.toml") {
        Ok(s) => {
            let _ = s.fusion_centre();
            let _ = s.all_estimators();
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
