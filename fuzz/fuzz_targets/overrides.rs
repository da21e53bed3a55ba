//! `--set KEY=VALUE` overrides on the bundled 1D and 2D scenes: each line of the input is one
//! override. Every input is a scene or a `SceneError` naming a key, never a panic or a stack
//! overflow (deep dotted keys), and a valid scene's sizes are bounded.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let overrides: Vec<String> = text.lines().take(64).map(str::to_string).collect();
    for base in ["s1", "chains_2d"] {
        match stresslet_scene::load(base, &overrides) {
            Ok(s) => {
                assert!(s.t_end / s.every <= stresslet_scene::MAX_SNAPSHOTS);
                if let stresslet_model::Domain::Plane { nx, ny, .. } = s.domain {
                    assert!(nx.checked_mul(ny).is_some());
                }
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
});
