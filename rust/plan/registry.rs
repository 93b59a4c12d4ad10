//! The planner names users type, parsed in one place: `random`, `high-to-low`,
//! `strips` (Table II's baselines), `plastr-<preset>` (the paper's PLASTR, [`Pi2`], in
//! a Table II configuration of [`PRESETS`]), and `plastr` with any
//! `-no-<mechanism>` after it (the project's planner, [`Elites`], with mechanisms
//! switched off for an ablation). [`by_name`] makes the planner a name names.

use super::elites::NAME as ELITES;
use super::heuristics::{HIGH_TO_LOW, RANDOM, STRIPS};
use super::{Elites, ElitesConfig, HighToLow, Mechanisms, Pi2, Pi2Config, Planner, Random, Strips, PRESETS};
use crate::error::{Error, Result};

/// A planner name, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlannerName {
    Random,
    HighToLow,
    Strips,
    /// The paper's PLASTR in the Table II configuration of that name ([`PRESETS`]).
    Pi2(&'static str),
    /// The project's planner with these mechanisms.
    Elites(Mechanisms),
}

/// The planners of a Table III run by name, in the table's order: the baselines,
/// the PLASTR presets, then the project's planner with every mechanism on.
pub fn names() -> Vec<String> {
    let mut all = vec![PlannerName::Random, PlannerName::HighToLow, PlannerName::Strips];
    all.extend(PRESETS.iter().map(|(p, _, _)| PlannerName::Pi2(p)));
    all.push(PlannerName::Elites(Mechanisms::default()));
    all.iter().map(PlannerName::name).collect()
}

impl PlannerName {
    /// The planner `name` names; an error names the bad name and the known ones.
    pub fn parse(name: &str) -> Result<Self> {
        if let Some(m) = Mechanisms::from_planner_name(name) {
            return m.map(Self::Elites);
        }
        let preset = name
            .strip_prefix(ELITES)
            .and_then(|rest| rest.strip_prefix('-'))
            .and_then(|rest| PRESETS.iter().find(|(p, _, _)| *p == rest));
        Ok(match (name, preset) {
            (_, Some((p, _, _))) => Self::Pi2(p),
            (RANDOM, _) => Self::Random,
            (HIGH_TO_LOW, _) => Self::HighToLow,
            (STRIPS, _) => Self::Strips,
            _ => {
                return Err(Error::Unknown {
                    what: "planner",
                    name: name.to_string(),
                    known: format!("{}, or plastr-no-<mechanism>", names().join(", ")),
                })
            }
        })
    }

    /// The name as users type it; [`PlannerName::parse`] gives `self` back.
    pub fn name(&self) -> String {
        match self {
            Self::Random => RANDOM.into(),
            Self::HighToLow => HIGH_TO_LOW.into(),
            Self::Strips => STRIPS.into(),
            Self::Pi2(p) => format!("{ELITES}-{p}"),
            Self::Elites(m) => m.planner_name(),
        }
    }

    /// A PLASTR planner: the paper's or the project's (they sample rollouts).
    pub fn is_plastr(&self) -> bool {
        matches!(self, Self::Pi2(_) | Self::Elites(_))
    }

    /// Whether its plans depend on a seed.
    pub fn takes_seed(&self) -> bool {
        matches!(self, Self::Random | Self::Pi2(_) | Self::Elites(_))
    }

    /// Whether it plans on worker threads (its plans never depend on how many).
    pub fn takes_threads(&self) -> bool {
        self.is_plastr()
    }

    /// Whether it was made for the paper's closed loop (plan on each raw measurement,
    /// the model fixed, all actions): Table II's planners, the baselines and PLASTR's
    /// presets. The project's planner was made for its own loop (fusion, online
    /// calibration, the stop rule), so a study runs each in the loop it was made for.
    pub fn paper_loop(&self) -> bool {
        !matches!(self, Self::Elites(_))
    }

    /// The planner with its defaults, `seed` and `threads` where it takes them.
    pub fn build(&self, seed: u64, threads: usize) -> Result<Box<dyn Planner>> {
        Ok(match self {
            Self::Random => Box::new(Random { seed }),
            Self::HighToLow => Box::new(HighToLow::default()),
            Self::Strips => Box::new(Strips::default()),
            Self::Pi2(p) => Box::new(Pi2::new(
                Pi2Config {
                    seed,
                    ..Pi2Config::preset(p)?
                },
                threads,
            )?),
            Self::Elites(mechanisms) => Box::new(Elites::new(
                ElitesConfig {
                    mechanisms: *mechanisms,
                    seed,
                    ..ElitesConfig::default()
                },
                threads,
            )?),
        })
    }
}

/// The planner `name` (see [`PlannerName`]) with its defaults, `seed` and `threads`
/// where it takes them (the baselines other than Random take neither).
pub fn by_name(name: &str, seed: u64, threads: usize) -> Result<Box<dyn Planner>> {
    PlannerName::parse(name)?.build(seed, threads)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_round_trips_and_builds_the_planner_it_names() {
        let mut all = names();
        assert_eq!(
            all,
            [
                "random",
                "high-to-low",
                "strips",
                "plastr-greedy",
                "plastr-strips",
                "plastr-random",
                "plastr"
            ]
        );
        all.push("plastr-no-keep-elites-no-refine".into());
        for name in &all {
            let parsed = PlannerName::parse(name).unwrap();
            assert_eq!(&parsed.name(), name);
            let p = by_name(name, 7, 2).unwrap();
            assert_eq!(&p.name(), name);
            assert_eq!(p.threads(), if parsed.takes_threads() { 2 } else { 1 });
            assert_eq!(parsed.is_plastr(), name.starts_with("plastr"));
        }
        assert!(!PlannerName::parse("strips").unwrap().takes_seed());
        for (name, paper) in [
            ("strips", true),
            ("random", true),
            ("high-to-low", true),
            ("plastr-random", true),
        ] {
            assert_eq!(PlannerName::parse(name).unwrap().paper_loop(), paper, "{name}");
        }
        assert!(!PlannerName::parse("plastr").unwrap().paper_loop());
        assert!(!PlannerName::parse("plastr-no-refine").unwrap().paper_loop());
        assert!(PlannerName::parse("random").unwrap().takes_seed());
    }

    #[test]
    fn bad_names_are_refused_with_the_known_ones() {
        for bad in [
            "",
            "plastr-",
            "plastr-fast",
            "Strips",
            "plastr-random-no-refine",
            "random-",
        ] {
            let e = PlannerName::parse(bad).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("unknown planner '{bad}'; known: random, ")),
                "{e}"
            );
        }
        let e = by_name("plastr-no-magic", 0, 1).err().unwrap().to_string();
        assert!(e.contains("unknown mechanism 'magic'"), "{e}");
        assert!(by_name("plastr", 0, 0).is_err(), "zero threads");
    }
}
