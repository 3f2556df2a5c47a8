//! Named robot-follow scenarios: every parameter of a preset, written into
//! the output so a folder says how it was made.

use std::fmt::Write as _;

use crate::SimError;

/// The scenario names `pvtrack sim robot --scenario` accepts.
pub const SCENARIOS: &[&str] = &[
    "open-field",
    "slope",
    "grove",
    "corridor",
    "crowd-crossing",
    "night",
    "stairs",
];

/// One robot-follow scenario's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Preset name.
    pub name: &'static str,
    /// Ground incline along the walk, degrees (the walk turns back halfway: up, then down).
    pub slope_deg: f32,
    /// Peak height of ground bumps, metres.
    pub roughness: f32,
    /// Trees scattered within 15 m of the walk.
    pub trees: usize,
    /// Half-width of an indoor corridor along the walk (with a ceiling), metres.
    pub corridor_half_width: Option<f32>,
    /// People crossing between robot and target.
    pub crossers: usize,
    /// Crossers dress like the target.
    pub look_alikes: bool,
    /// Low light, sensor noise, motion blur, street lamps that over-expose.
    pub night: bool,
    /// A flight of stairs on the walk (12 steps of 0.15 × 0.30 m).
    pub stairs: bool,
    /// Trot shake: roll/pitch amplitude, degrees.
    pub shake_deg: f32,
    /// Trot shake frequency, Hz.
    pub shake_hz: f32,
    /// Random jolts per second (3–6° kicks that die out in ~0.12 s).
    pub jolts_per_s: f32,
    /// Chance per LiDAR frame that a 100–300 ms drop starts.
    pub drop_chance: f32,
    /// Distance the robot keeps behind the target, metres (1.5–4).
    pub follow_m: f32,
    /// Target's walking speed, m/s.
    pub walk_speed: f32,
    /// LiDAR height above the ground (body + mast), metres.
    pub mast_m: f32,
}

impl Scenario {
    /// The preset called `name`.
    pub fn named(name: &str) -> Result<Self, SimError> {
        let base = Scenario {
            name: "open-field",
            slope_deg: 0.0,
            roughness: 0.04,
            trees: 6,
            corridor_half_width: None,
            crossers: 0,
            look_alikes: false,
            night: false,
            stairs: false,
            shake_deg: 3.0,
            shake_hz: 2.5,
            jolts_per_s: 0.3,
            drop_chance: 0.02,
            follow_m: 2.5,
            walk_speed: 1.2,
            mast_m: 0.65,
        };
        let s = match name {
            "open-field" => base,
            "slope" => Scenario {
                name: "slope",
                slope_deg: 12.0,
                shake_deg: 4.0,
                walk_speed: 1.0,
                ..base
            },
            "grove" => Scenario {
                name: "grove",
                trees: 70,
                roughness: 0.06,
                follow_m: 2.0,
                ..base
            },
            "corridor" => Scenario {
                name: "corridor",
                corridor_half_width: Some(1.1),
                trees: 0,
                roughness: 0.0,
                shake_deg: 2.0,
                follow_m: 2.0,
                walk_speed: 1.1,
                ..base
            },
            "crowd-crossing" => Scenario {
                name: "crowd-crossing",
                crossers: 10,
                look_alikes: true,
                follow_m: 3.5,
                ..base
            },
            "night" => Scenario {
                name: "night",
                night: true,
                trees: 3,
                ..base
            },
            "stairs" => Scenario {
                name: "stairs",
                stairs: true,
                roughness: 0.07,
                shake_deg: 7.0,
                shake_hz: 2.8,
                jolts_per_s: 1.0,
                drop_chance: 0.05,
                walk_speed: 0.9,
                ..base
            },
            _ => {
                return Err(SimError::UnknownScenario {
                    name: name.to_string(),
                    known: SCENARIOS,
                })
            }
        };
        Ok(s)
    }

    /// The scenario with its trot shake changed: amplitude `shake_deg` (roll; pitch swings 0.6
    /// of it at twice the rate), 0–30°, and frequency `shake_hz`, above 0 and at most 10 Hz.
    /// Neither draws a random number, so the scene is otherwise the preset's, seed for seed.
    pub fn with_shake(
        self,
        shake_deg: Option<f32>,
        shake_hz: Option<f32>,
    ) -> Result<Self, SimError> {
        let bad = |name, reason: &str| SimError::BadParameter {
            name,
            reason: reason.to_string(),
        };
        let shake_deg = match shake_deg {
            Some(d) if !(0.0..=30.0).contains(&d) => {
                return Err(bad("shake_deg", &format!("{d} is not in 0–30 degrees")))
            }
            Some(d) => d,
            None => self.shake_deg,
        };
        let shake_hz = match shake_hz {
            Some(f) if !(f > 0.0 && f <= 10.0) => {
                return Err(bad("shake_hz", &format!("{f} is not in (0, 10] Hz")))
            }
            Some(f) => f,
            None => self.shake_hz,
        };
        Ok(Self {
            shake_deg,
            shake_hz,
            ..self
        })
    }

    /// Every parameter as `key = value` lines.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "scenario = {}", self.name);
        let _ = writeln!(s, "slope_deg = {}", self.slope_deg);
        let _ = writeln!(s, "roughness_m = {}", self.roughness);
        let _ = writeln!(s, "trees = {}", self.trees);
        let corridor = self
            .corridor_half_width
            .map_or("none".to_string(), |w| w.to_string());
        let _ = writeln!(s, "corridor_half_width_m = {corridor}");
        let _ = writeln!(s, "crossers = {}", self.crossers);
        let _ = writeln!(s, "look_alikes = {}", self.look_alikes);
        let _ = writeln!(s, "night = {}", self.night);
        let _ = writeln!(s, "stairs = {}", self.stairs);
        let _ = writeln!(s, "shake_deg = {}", self.shake_deg);
        let _ = writeln!(s, "shake_hz = {}", self.shake_hz);
        let _ = writeln!(s, "jolts_per_s = {}", self.jolts_per_s);
        let _ = writeln!(s, "drop_chance_per_frame = {}", self.drop_chance);
        let _ = writeln!(s, "follow_m = {}", self.follow_m);
        let _ = writeln!(s, "walk_speed_mps = {}", self.walk_speed);
        let _ = writeln!(s, "mast_m = {}", self.mast_m);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_scenario_exists_and_unknown_names_are_refused() {
        for name in SCENARIOS {
            let s = Scenario::named(name).unwrap();
            assert_eq!(s.name, *name);
            assert!((1.5..=4.0).contains(&s.follow_m));
            assert!((2.0..=8.0).contains(&s.shake_deg) && (2.0..=3.0).contains(&s.shake_hz));
            assert!((0.5..=0.8).contains(&s.mast_m));
            assert!(s.describe().contains(&format!("scenario = {name}")));
        }
        let stairs = Scenario::named("stairs").unwrap();
        let harsh = stairs.clone().with_shake(Some(18.0), None).unwrap();
        assert_eq!((harsh.shake_deg, harsh.shake_hz), (18.0, stairs.shake_hz));
        assert_eq!(
            Scenario {
                shake_deg: stairs.shake_deg,
                ..harsh.clone()
            },
            stairs
        );
        assert!(harsh.describe().contains("shake_deg = 18\n"));
        for (deg, hz) in [
            (Some(-1.0), None),
            (Some(31.0), None),
            (Some(f32::NAN), None),
            (None, Some(0.0)),
            (None, Some(f32::NAN)),
            (None, Some(11.0)),
        ] {
            let err = stairs.clone().with_shake(deg, hz).unwrap_err();
            assert!(
                matches!(err, SimError::BadParameter { .. }),
                "{deg:?} {hz:?}: {err}"
            );
        }
        let err = Scenario::named("moon").unwrap_err();
        assert!(err
            .to_string()
            .starts_with("unknown scenario \"moon\" (known: open-field, slope"));
    }
}
