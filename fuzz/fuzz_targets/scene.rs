//! The scene parser and validator on arbitrary text: every input is a scene or a
//! `SceneError`, never a panic. Lines after a `---` line are `--set` overrides.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (scene, overrides) = text.split_once("\n---\n").unwrap_or((text, ""));
    let overrides: Vec<String> = overrides.lines().map(str::to_string).collect();
    if let Ok(s) = stresslet_scene::parse(scene, "fuzz", "fuzz", &overrides) {
        // a valid scene builds its model, grid and linear analysis without panicking
        if let Ok(m) = s.build_model() {
            let _ = stresslet_model::linear::well_posedness(&*m);
            let _ = m.linear_matrix(1.0);
        }
        if s.domain.points() <= 1 << 16 {
            let _ = s.grid();
        }
    }
});
