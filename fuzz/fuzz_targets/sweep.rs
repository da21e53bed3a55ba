//! The sweep-file parser on arbitrary text: every input is a sweep or a `SweepError`, never
//! a panic, an overflow or an allocation the sweep's size does not justify. Valid sweeps
//! answer their size and any point's coordinates, and (for bundled scenes) their identity.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(spec) = stresslet_sweep::SweepSpec::parse(text) else {
        return;
    };
    let n = spec.len();
    assert!(n >= 1 && n <= stresslet_sweep::MAX_POINTS, "{n} points");
    for id in [0, n / 2, n - 1] {
        let (values, repeat) = spec.point(id);
        assert_eq!(values.len(), spec.axes.len());
        assert!(repeat < spec.repeats);
    }
    // the identity loads the base scene: only bundled ones (no file system from the fuzzer)
    if stresslet_scene::bundled(&spec.scene).is_some() {
        let _ = spec.identity();
    }
});
