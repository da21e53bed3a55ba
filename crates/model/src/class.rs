//! What a sweep point turned out to be: the linear phases and the nonlinear states, one type
//! for the classifier, the sweep rows, the phase-diagram colours and Python, spelled in files
//! as the snake_case names below.

use crate::linear::Phase;
use std::fmt;
use std::str::FromStr;

/// The class of a state point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// Perturbations decay without oscillating.
    Stable,
    /// Perturbations decay while oscillating.
    Damped,
    /// A static segregated pattern.
    Segregation,
    /// The linear theory's growing oscillation (a linear sweep's phase).
    GrowingOscillation,
    /// B̃0 ≤ 0: the mechanical (contractile) instability.
    Contractile,
    /// A pattern moving at a constant speed.
    Travelling,
    /// Two species swapping places periodically (a standing oscillation).
    Swap,
    /// Swap first, travelling later in the same run.
    Coexistence,
    /// A finite-time singularity stopped the run.
    Blowup,
    /// The run failed or ended too early to say.
    Failed,
    /// The run outgrew its finest grid: no class at this resolution.
    Unresolved,
    /// A travelling carrier whose sidebands turn at another rate: a quasi-periodic, modulated
    /// wave (not a rigid one).
    Modulated,
    /// The run crawled to a halt before its end (status `stalled`): no class.
    Stalled,
}

impl Class {
    /// Every class, in the order above.
    pub const ALL: [Class; 13] = [
        Class::Stable,
        Class::Damped,
        Class::Segregation,
        Class::GrowingOscillation,
        Class::Contractile,
        Class::Travelling,
        Class::Swap,
        Class::Coexistence,
        Class::Blowup,
        Class::Failed,
        Class::Unresolved,
        Class::Modulated,
        Class::Stalled,
    ];

    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Class::Stable => "stable",
            Class::Damped => "damped",
            Class::Segregation => "segregation",
            Class::GrowingOscillation => "growing_oscillation",
            Class::Contractile => "contractile",
            Class::Travelling => "travelling",
            Class::Swap => "swap",
            Class::Coexistence => "coexistence",
            Class::Blowup => "blowup",
            Class::Failed => "failed",
            Class::Unresolved => "unresolved",
            Class::Modulated => "modulated",
            Class::Stalled => "stalled",
        }
    }
}

impl From<Phase> for Class {
    fn from(p: Phase) -> Class {
        match p {
            Phase::Stable => Class::Stable,
            Phase::Damped => Class::Damped,
            Phase::Segregation => Class::Segregation,
            Phase::GrowingOscillation => Class::GrowingOscillation,
            Phase::Contractile => Class::Contractile,
        }
    }
}

impl fmt::Display for Class {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Class {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::status::from_name(s, &Class::ALL, Class::as_str, "class")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_reads_back_from_its_name_and_its_json() {
        let json: Vec<String> = Class::ALL
            .iter()
            .map(|c| serde_json::to_string(c).expect("json"))
            .collect();
        for (c, j) in Class::ALL.into_iter().zip(&json) {
            assert_eq!(j.trim_matches('"').parse::<Class>(), Ok(c), "{j}");
        }
        assert_eq!(
            Class::from(Phase::GrowingOscillation).as_str(),
            Phase::GrowingOscillation.as_str()
        );
        assert!("travelling_wave".parse::<Class>().is_err());
    }
}
