//! The options both binaries share: scenario overrides and the campaign's.

use clap::builder::PossibleValue;
use clap::ValueEnum;
use ofsim::campaign::Profile;
use ofsim::scenario::{parse_set_args, Scenario};
use std::path::{Path, PathBuf};

/// Load a scenario with its `--set` overrides.
pub fn load(path: &Path, set: &[String]) -> Result<Scenario, crate::exit::CliError> {
    Ok(Scenario::load(path, &parse_set_args(set)?)?)
}

/// Load a scenario for the simulator alone: one that measures something from frames (its flow
/// sensor, `sensing.target` or `sensing.obstacles` is `vision`) is refused (it needs a vision
/// layer: `ofvision` flies it).
pub fn load_for_sim(path: &Path, set: &[String]) -> Result<Scenario, crate::exit::CliError> {
    let sc = load(path, set)?;
    if sc.needs_vision() {
        return Err(crate::exit::CliError::refused(format!(
            "{}: it measures something from frames (flow.mode, sensing.target or sensing.obstacles is `vision`): fly it with `ofvision`",
            path.display()
        )));
    }
    Ok(sc)
}

/// The overrides a `--sensing` spec stands for: `vision` (every input from the frames),
/// `truth` (none: the ideal flow and the true geometry), or a comma-separated list of
/// `flow=vision|truth`, `target=vision|truth`, `obstacles=vision|truth`.
pub fn sensing_overrides(spec: &str) -> Result<Vec<String>, crate::exit::CliError> {
    let all = |v: &str| {
        vec![
            format!("flow={v}"),
            format!("target={v}"),
            format!("obstacles={v}"),
        ]
    };
    let items = match spec {
        "vision" | "truth" => all(spec),
        _ => spec.split(',').map(str::to_owned).collect(),
    };
    let mut given = Vec::new();
    items
        .iter()
        .map(|item| {
            let bad = || {
                crate::exit::CliError::refused(format!(
                    "--sensing {spec}: `{item}` is not INPUT=SOURCE (inputs flow, target, obstacles; sources vision, truth)"
                ))
            };
            let (input, source) = item.split_once('=').ok_or_else(bad)?;
            if !matches!(source, "vision" | "truth") {
                return Err(bad());
            }
            // `flow=vision,flow=truth` flew the last one said, silently.
            if given.contains(&input) {
                return Err(crate::exit::CliError::refused(format!(
                    "--sensing {spec}: `{input}` is given twice"
                )));
            }
            given.push(input);
            Ok(match (input, source) {
                ("flow", "vision") => "flow.mode=\"vision\"".to_owned(),
                ("flow", _) => "flow.mode=\"ideal\"".to_owned(),
                ("target" | "obstacles", s) => format!("sensing.{input}=\"{s}\""),
                _ => return Err(bad()),
            })
        })
        .collect()
}

/// A value of `--profiles`: a profile, or `all` of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProfileArg {
    /// Every profile.
    All,
    /// One.
    One(Profile),
}

impl ValueEnum for ProfileArg {
    fn value_variants<'a>() -> &'a [Self] {
        const N: usize = Profile::ALL.len();
        const V: [ProfileArg; N + 1] = {
            let mut v = [ProfileArg::All; N + 1];
            let mut i = 0;
            while i < N {
                v[i + 1] = ProfileArg::One(Profile::ALL[i]);
                i += 1;
            }
            v
        };
        &V
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            Self::All => "all",
            Self::One(p) => p.name(),
        }))
    }
}

/// The profiles named (`all`: every one), without repeats, in the order given.
pub fn profiles(args: &[ProfileArg]) -> Vec<Profile> {
    if args.contains(&ProfileArg::All) {
        return Profile::ALL.to_vec();
    }
    let mut out = Vec::new();
    for a in args {
        if let ProfileArg::One(p) = a {
            if !out.contains(p) {
                out.push(*p);
            }
        }
    }
    out
}

/// The campaign options `ofsim campaign` and `ofvision campaign` share (each adds its scenario
/// and its own default number of runs).
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// Profiles, comma-separated (`all` for every one).
    #[arg(long, value_delimiter = ',', default_value = "nominal")]
    pub profiles: Vec<ProfileArg>,
    /// The fault level (default: each profile's own; the nominal profile has none and is flown
    /// at 0).
    #[arg(long)]
    pub level: Option<f64>,
    /// Levels to sweep, to find where a profile stops working.
    #[arg(long, value_delimiter = ',')]
    pub levels: Vec<f64>,
    /// Fly one run again, with its log and a figure, into --out.
    #[arg(long)]
    pub replay: Option<u64>,
    /// JSON summary (or, with --replay, the run's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// With --replay: also write the run as `flight.mcap` (Foxglove) into its folder.
    #[arg(long, requires = "replay")]
    pub mcap: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Fly only shard K/N of the runs (index = K mod N) and write its part into --out, for
    /// `ofsim campaign-merge` (a cluster's job array: one shard a task).
    #[arg(long, default_value = "0/1")]
    pub shard: ofsim::sweep::Shard,
    /// Override a scenario value for every run: KEY=VALUE, repeatable (in the replay commands
    /// too).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

impl CampaignArgs {
    /// The `--set` arguments as a command line suffix (for the replay commands).
    pub fn set_suffix(&self) -> String {
        self.overrides
            .iter()
            .map(|o| format!(" --set '{o}'"))
            .collect()
    }
}

impl CampaignArgs {
    /// The levels of profile `p`: `--levels`, else `--level`, else the profile's own
    /// ([`Profile::levels`]: the nominal profile's is 0, whatever is asked).
    pub fn levels_of(&self, p: Profile) -> Result<Vec<f64>, ofsim::campaign::CampaignError> {
        if self.levels.is_empty() {
            p.levels(self.level.as_slice())
        } else {
            p.levels(&self.levels)
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::sensing_overrides;

    #[test]
    fn a_sensing_spec_names_each_input_once() {
        assert_eq!(
            sensing_overrides("flow=vision,target=truth").unwrap(),
            ["flow.mode=\"vision\"", "sensing.target=\"truth\""]
        );
        assert_eq!(sensing_overrides("vision").unwrap().len(), 3);
        let twice = sensing_overrides("flow=vision,flow=truth").unwrap_err();
        assert_eq!(twice.code, crate::exit::REFUSED);
        assert!(
            twice.message.contains("`flow` is given twice"),
            "{}",
            twice.message
        );
        assert!(sensing_overrides("target=maybe").is_err());
        assert!(sensing_overrides("").is_err());
    }
}
