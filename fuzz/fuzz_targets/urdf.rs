//! The URDF loader on any text: a model or a typed error, never a panic or a hang. A model it
//! accepts has finite, positive masses.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = hyq_gpu::urdf::load_from_str(text) {
        let mass = model.total_mass();
        assert!(
            mass.is_finite() && mass > 0.0,
            "accepted a model of mass {mass}"
        );
    }
});
