//! Campaigns from the command line: every profile at its levels, with a progress bar and a
//! line per profile and level.

use crate::args::CampaignArgs;
use crate::exit::CliError;
use ofsim::campaign::{campaign, Plan, Profile, ProfileSummary};
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;

/// Fly `plan` for every profile at its levels ([`CampaignArgs::levels_of`]) with `fly`; a line
/// per profile and level on stderr, after `tool: `.
pub fn campaigns(
    plan: &Plan<'_>,
    profiles: &[Profile],
    args: &CampaignArgs,
    tool: &str,
    fly: &(dyn Fn(&Scenario) -> Summary + Sync),
) -> Result<Vec<ProfileSummary>, CliError> {
    let mut rows = Vec::new();
    for p in profiles {
        for level in args.levels_of(*p) {
            let t0 = std::time::Instant::now();
            let bar = crate::progress::bar(plan.runs, p.name(), !args.quiet);
            let r = campaign(plan, *p, level, fly, &|| bar.inc(1))?;
            bar.finish_and_clear();
            eprintln!(
                "{tool}: {} at {level}: {:.2} % of {} in {:.1} s",
                p.name(),
                100.0 * r.success_rate,
                plan.runs,
                t0.elapsed().as_secs_f64()
            );
            rows.push(r);
        }
    }
    Ok(rows)
}
