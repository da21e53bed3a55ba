//! Scenes shipped inside the binary, so `stresslet run s1` works from any directory.

const SCENES: &[(&str, &str)] = &[
    ("s1", include_str!("../../../configs/scenes/s1.toml")),
    (
        "s1_modes",
        include_str!("../../../configs/scenes/s1_modes.toml"),
    ),
    ("s2", include_str!("../../../configs/scenes/s2.toml")),
    ("s3", include_str!("../../../configs/scenes/s3.toml")),
    ("s4", include_str!("../../../configs/scenes/s4.toml")),
    ("s5", include_str!("../../../configs/scenes/s5.toml")),
    ("s6", include_str!("../../../configs/scenes/s6.toml")),
    ("s7", include_str!("../../../configs/scenes/s7.toml")),
    ("s8", include_str!("../../../configs/scenes/s8.toml")),
    ("s9", include_str!("../../../configs/scenes/s9.toml")),
    ("swap", include_str!("../../../configs/scenes/swap.toml")),
    (
        "swap_exponential",
        include_str!("../../../configs/scenes/swap_exponential.toml"),
    ),
    (
        "chains_2d",
        include_str!("../../../configs/scenes/chains_2d.toml"),
    ),
    (
        "chains_3d",
        include_str!("../../../configs/scenes/chains_3d.toml"),
    ),
    (
        "cell_anchors_2d",
        include_str!("../../../configs/scenes/cell_anchors_2d.toml"),
    ),
    (
        "cell_free_disk",
        include_str!("../../../configs/scenes/cell_free_disk.toml"),
    ),
    (
        "cell_web",
        include_str!("../../../configs/scenes/cell_web.toml"),
    ),
    (
        "travelling",
        include_str!("../../../configs/scenes/travelling.toml"),
    ),
    (
        "punctum_2d",
        include_str!("../../../configs/scenes/punctum_2d.toml"),
    ),
];

/// The text of a bundled scene.
pub fn bundled(name: &str) -> Option<&'static str> {
    SCENES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Names of the bundled scenes.
pub fn bundled_names() -> Vec<&'static str> {
    SCENES.iter().map(|(n, _)| *n).collect()
}
