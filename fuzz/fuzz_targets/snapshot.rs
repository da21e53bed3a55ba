//! The readers of untrusted files on arbitrary bytes — the snapshot reader behind
//! `initial.kind = "file"` and the checkpoint reader behind `--resume`: an error or a value,
//! never a panic or a hang. The seed corpus holds a run file and a checkpoint.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::io::Write;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("stresslet-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("input.h5");
    let Ok(mut f) = std::fs::File::create(&path) else {
        return;
    };
    if f.write_all(data).is_err() {
        return;
    }
    drop(f);
    let _ = stresslet_io::read_snapshot(&path, -1, &["eps", "rho", "phi"]);
    let _ = stresslet_io::read_snapshot(&path, 0, &["rho"]);
    let _ = stresslet_io::read_checkpoint(&path);
});
