//! The `estimate` configuration on any bytes: errors, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use registration_app::config::Config;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = registration_recording::text::utf8_text(data.to_vec()) else {
        return;
    };
    if let Err(e) = Config::from_toml_str(&text, "fuzz.toml", std::path::Path::new(".")) {
        let _ = e.to_string();
    }
});
