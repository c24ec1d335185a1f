//! Campaigns from the command line: every profile at its levels, with a progress bar and a
//! line per profile and level; a shard of them (`--shard K/N`) as a part to merge.

use crate::args::CampaignArgs;
use crate::exit::CliError;
use ofsim::campaign::{campaign, campaign_tally, Plan, Profile, ProfileSummary, ShardPart};
use ofsim::metrics::Summary;
use ofsim::provenance::Provenance;
use ofsim::scenario::Scenario;
use ofsim::sweep::Shard;

/// What a campaign gives: the summaries, or, for one shard, its part.
pub enum Campaign {
    /// Every run flown.
    Whole(Vec<ProfileSummary>),
    /// One shard's runs, to merge with the others (`ofsim campaign-merge`).
    Part(Box<ShardPart>),
}

/// Fly `plan` for every profile at its levels ([`CampaignArgs::levels_of`]) with `fly`; a line
/// per profile and level on stderr, after `tool: `.
pub fn campaigns(
    plan: &Plan<'_>,
    profiles: &[Profile],
    args: &CampaignArgs,
    tool: &str,
    fly: &(dyn Fn(&Scenario) -> Summary + Sync),
) -> Result<Campaign, CliError> {
    let mut rows = Vec::new();
    let mut tallies = Vec::new();
    let shard = plan.shard;
    let shard_runs = (plan.runs + (shard.n - 1 - shard.k) as u64) / shard.n as u64;
    for p in profiles {
        for level in args.levels_of(*p).map_err(CliError::refused)? {
            let t0 = std::time::Instant::now();
            let bar = crate::progress::bar(shard_runs, p.name(), !args.quiet);
            let done = || bar.inc(1);
            if shard == Shard::ALL {
                let r = campaign(plan, *p, level, fly, &done).map_err(CliError::refused)?;
                eprintln!(
                    "{tool}: {} at {level}: {:.2} % of {} in {:.1} s",
                    p.name(),
                    100.0 * r.success_rate,
                    plan.runs,
                    t0.elapsed().as_secs_f64()
                );
                rows.push(r);
            } else {
                let t = campaign_tally(plan, *p, level, fly, &done).map_err(CliError::refused)?;
                eprintln!(
                    "{tool}: {} at {level}: shard {}/{}: {} of {} landed in {:.1} s",
                    p.name(),
                    shard.k,
                    shard.n,
                    t.succeeded,
                    t.runs,
                    t0.elapsed().as_secs_f64()
                );
                tallies.push((*p, level, t));
            }
            bar.finish_and_clear();
        }
    }
    Ok(if shard == Shard::ALL {
        Campaign::Whole(rows)
    } else {
        Campaign::Part(Box::new(ShardPart {
            replay_prefix: plan.replay_prefix.clone(),
            seed: plan.base.seed,
            runs: plan.runs,
            shard: (shard.k, shard.n),
            tallies,
            provenance: None,
        }))
    })
}

/// Write a campaign's result: the summaries (printed as a table, and as JSON into `out` when
/// given), or a shard's part into `out` (required); both carry `provenance`.
pub fn write(
    result: &Campaign,
    out: Option<&std::path::Path>,
    provenance: &Provenance,
) -> Result<(), CliError> {
    match result {
        Campaign::Whole(rows) => {
            print!("{}", ofsim::campaign::report(rows));
            if let Some(o) = out {
                let json = ofsim::campaign::to_json(rows, provenance).map_err(CliError::output)?;
                ofio::output::write_atomic(o, &json)?;
            }
        }
        Campaign::Part(part) => {
            let o = out.ok_or_else(|| CliError::refused("--shard needs --out for its part"))?;
            let part = ShardPart {
                provenance: Some(provenance.clone()),
                ..(**part).clone()
            };
            let json = serde_json::to_vec_pretty(&part).map_err(CliError::output)?;
            ofio::output::write_atomic(o, &json)?;
            eprintln!("wrote the part {}", o.display());
        }
    }
    Ok(())
}

/// The largest campaign part read, bytes.
pub const MAX_PART_BYTES: u64 = 64 << 20;

/// Merge the parts of every shard of one campaign into `out` (and print the table).
pub fn merge(parts: &[std::path::PathBuf], out: &std::path::Path) -> Result<(), CliError> {
    let mut read = Vec::new();
    for p in parts {
        let bytes = ofio::input::read_regular(p, MAX_PART_BYTES).map_err(CliError::refused)?;
        let part: ShardPart = serde_json::from_slice(&bytes)
            .map_err(|e| CliError::refused(format!("{}: not a campaign part: {e}", p.display())))?;
        read.push(part);
    }
    let rows = ofsim::campaign::merge_parts(&read).map_err(CliError::refused)?;
    let provenance = read
        .first()
        .and_then(|p| p.provenance.clone())
        .ok_or_else(|| {
            CliError::refused("a part without provenance (written by an older ofsim)")
        })?;
    write(&Campaign::Whole(rows), Some(out), &provenance)
}
