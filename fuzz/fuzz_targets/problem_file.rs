//! The TOML front end and validation: any bytes as a problem file must give a problem or an
//! error, never a panic, a hang or unbounded memory; a valid problem's model must expand.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigid_tmin::model::Model;
use rigid_tmin::problem::Problem;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(problem) = Problem::parse("fuzz.toml", text) {
        let _ = Model::new(&problem);
    }
});
