//! Every bundled scene, shrunk (n = 64, or 16 × 16 in 2D and 16³ in 3D, to a short end time), run through the
//! CLI's path (prepare, execute, run.h5), and the bits of what its run file holds (times,
//! every snapshot, every diagnostic row) hashed and compared with the hashes recorded in
//! `tests/golden/checksums.txt`. A refactor that is meant to change nothing must leave them
//! all equal; a change of the numerics changes them on purpose, and is re-recorded with
//! `STRESSLET_BLESS=1 cargo test --release golden` (the new file is then part of the commit
//! that changes the numbers, with the reason).
//!
//! The hashes are of floating-point bits, so they hold on one machine kind: rustfft picks its
//! SIMD kernels by CPU, and a CPU without AVX may round differently.

use std::path::Path;

const CHECKSUMS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/checksums.txt");

/// FNV-1a over 64-bit words.
fn hash_words(h: &mut u64, words: impl IntoIterator<Item = u64>) {
    for w in words {
        for b in w.to_le_bytes() {
            *h ^= u64::from(b);
            *h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// The shrunk overrides of a bundled scene.
fn shrunk(name: &str) -> Vec<String> {
    let scene = stresslet::scene::load(name, &[]).expect("bundled scene");
    let t_end = scene
        .t_end
        .min(if scene.two_d.is_some() { 0.2 } else { 1.0 });
    let mut set = vec![
        format!("time.t_end={t_end:?}"),
        format!("output.every={:?}", t_end / 5.0),
    ];
    if scene.two_d.is_some() {
        set.extend(["domain.nx=16".to_string(), "domain.ny=16".to_string()]);
        if scene.domain.dim() == 3 {
            set.push("domain.nz=16".to_string());
        }
    } else {
        set.push("domain.n=64".to_string());
    }
    set
}

/// The hash of a run file's data: its times, each field's snapshots, each diagnostic column.
fn run_hash(run_h5: &Path) -> u64 {
    let data = stresslet::io::read_run(run_h5).expect("run file");
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    hash_words(&mut h, data.t.iter().map(|v| v.to_bits()));
    for (name, snaps) in &data.fields {
        hash_words(&mut h, name.bytes().map(u64::from));
        for s in snaps {
            hash_words(&mut h, s.iter().map(|v| v.to_bits()));
        }
    }
    for (name, col) in &data.diagnostics {
        hash_words(&mut h, name.bytes().map(u64::from));
        hash_words(&mut h, col.iter().map(|v| v.to_bits()));
    }
    h
}

fn run_scene(name: &str, dir: &Path) -> u64 {
    let scene = stresslet::scene::load(name, &shrunk(name)).expect("scene");
    let allow = scene.allow_ill_posed;
    let prepared = stresslet::run::prepare(scene, allow).expect("prepare");
    let out = dir.join(name);
    prepared
        .execute(stresslet::run::RunOptions::new(&out))
        .expect("run");
    run_hash(&out.join("run.h5"))
}

#[test]
fn every_bundled_scene_writes_the_recorded_run_data_bit_for_bit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let got: Vec<(String, u64)> = stresslet::scene::bundled_names()
        .iter()
        .map(|n| (n.to_string(), run_scene(n, dir.path())))
        .collect();
    let text: String = got.iter().map(|(n, h)| format!("{n} {h:016x}\n")).collect();
    if std::env::var_os("STRESSLET_BLESS").is_some() {
        std::fs::create_dir_all(Path::new(CHECKSUMS).parent().expect("dir")).expect("mkdir");
        std::fs::write(CHECKSUMS, &text).expect("write checksums");
        eprintln!("recorded {CHECKSUMS}:\n{text}");
        return;
    }
    let recorded = std::fs::read_to_string(CHECKSUMS).expect("tests/golden/checksums.txt");
    let want: std::collections::BTreeMap<&str, &str> =
        recorded.lines().filter_map(|l| l.split_once(' ')).collect();
    let mut wrong = vec![];
    for (name, h) in &got {
        match want.get(name.as_str()) {
            Some(w) if *w == format!("{h:016x}") => {}
            Some(w) => wrong.push(format!("{name}: {h:016x}, recorded {w}")),
            None => wrong.push(format!("{name}: {h:016x}, not recorded")),
        }
    }
    assert_eq!(want.len(), got.len(), "recorded scenes: {recorded}");
    assert!(
        wrong.is_empty(),
        "run data changed (re-record with STRESSLET_BLESS=1 only if that is intended):\n{}",
        wrong.join("\n")
    );
}
