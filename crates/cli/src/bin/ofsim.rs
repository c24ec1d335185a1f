//! `ofsim`: fly scenarios, sweep starts, merge sweep shards, run campaigns, write the paper's
//! report.
//!
//! ```text
//! ofsim fly data/scenarios/tracking.toml --out runs/tracking [--set controller.k_p_m_s=3]
//! ofsim sweep data/scenarios/fov_domain.toml --out fov.csv [--shard 0/4]
//! ofsim merge fov-0.csv fov-1.csv ... --out fov.csv --scenario data/scenarios/fov_domain.toml
//! ofsim campaign data/scenarios/noisy_tracking.toml --profiles all --runs 1000
//! ofsim report --out report
//! ofsim attitude-sweep data/scenarios/noisy_tracking.toml --omegas 6,8,10,12 --seeds 16
//! ```
//!
//! Exit codes: 0 success, 1 the run failed (no safe landing, a report check disagrees), 2
//! refused input, 3 an output that could not be written.

use clap::{Parser, Subcommand};
use ofcli::args::{load, load_for_sim, profiles, CampaignArgs};
use ofcli::exit::{main_with, CliError, Outcome};
use ofcli::plot;
use ofcli::report::position_velocity_panels;
use ofcli::run_folder::{self, Figure};
use ofio::output::StagedDir;
use ofsim::campaign::{run_scenario, Plan};
use ofsim::scenario::Scenario;
use ofsim::sweep::{merge, run_sweep, write_rows, Shard};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ofsim",
    version,
    about = "Rigid-body RMAX simulator flying ofcore: the paper's scenarios"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Fly one scenario; print its summary; write log.csv, summary.json and a figure.
    Fly {
        /// The scenario file.
        scenario: PathBuf,
        /// Output folder (default runs/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario value: KEY=VALUE (TOML syntax), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Skip the figure.
        #[arg(long)]
        no_plots: bool,
        /// Also write the flight as `flight.mcap` (Foxglove: pose, velocity, flow, setpoints).
        #[arg(long)]
        mcap: bool,
    },
    /// Fly the scenario's [sweep] grid of starts (or one shard of it) in parallel.
    Sweep {
        /// The scenario file (with a [sweep] table).
        scenario: PathBuf,
        /// Output CSV.
        #[arg(long)]
        out: PathBuf,
        /// Shard K/N (0-based K): only starts with index = K mod N.
        #[arg(long, default_value = "0/1")]
        shard: Shard,
        /// Override a scenario value: KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Draw the domain figure next to the CSV (whole sweeps).
        #[arg(long)]
        plot: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Join sweep shards into one CSV.
    Merge {
        /// The part files.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output CSV.
        #[arg(long)]
        out: PathBuf,
        /// The sweep's scenario, to check that no start is missing.
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// The main job: all the paper's scenarios, figures and a summary table.
    Report {
        /// Folder of the scenario files (default: the repository's data/scenarios).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Monte Carlo campaigns: seeded runs over random starts and fault draws, per profile.
    Campaign {
        /// The scenario file.
        scenario: PathBuf,
        /// Runs per profile (and per level).
        #[arg(long, default_value_t = 1000)]
        runs: u64,
        #[command(flatten)]
        campaign: CampaignArgs,
    },
    /// Join the parts of a sharded campaign (`campaign --shard K/N --out part-K.json`) into its
    /// summary: the same JSON as the unsharded campaign's, bit for bit.
    CampaignMerge {
        /// The parts, every shard once.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The campaign's JSON.
        #[arg(long)]
        out: PathBuf,
    },
    /// The slowest attitude loop that lands every seed of a scenario.
    AttitudeSweep {
        /// The scenario file.
        scenario: PathBuf,
        /// Natural frequencies to try, rad/s.
        #[arg(long, value_delimiter = ',', default_value = "6,7,8,9,10,12,14")]
        omegas: Vec<f64>,
        /// Seeds 1..=N.
        #[arg(long, default_value_t = 16)]
        seeds: u64,
    },
}

fn main() -> ExitCode {
    main_with("ofsim", || match Cli::parse().cmd {
        Cmd::Fly {
            scenario,
            out,
            overrides,
            no_plots,
            mcap,
        } => fly(&load_for_sim(&scenario, &overrides)?, out, !no_plots, mcap),
        Cmd::Sweep {
            scenario,
            out,
            shard,
            overrides,
            plot,
            quiet,
        } => sweep(
            &load(&scenario, &overrides)?,
            &scenario,
            &out,
            shard,
            plot,
            quiet,
        ),
        Cmd::Merge {
            parts,
            out,
            scenario,
        } => merge_parts(&parts, &out, scenario.as_deref()),
        Cmd::Report {
            scenarios,
            out,
            quiet,
        } => write_report(scenarios, &out, quiet),
        Cmd::Campaign {
            scenario,
            runs,
            campaign,
        } => run_campaign(&scenario, runs, &campaign),
        Cmd::CampaignMerge { parts, out } => {
            ofcli::campaigns::merge(&parts, &out)?;
            Ok(Outcome::Success)
        }
        Cmd::AttitudeSweep {
            scenario,
            omegas,
            seeds,
        } => attitude_sweep(&load_for_sim(&scenario, &[])?, &omegas, seeds),
    })
}

/// Fly `sc` into `out` (default runs/NAME) and print its summary. Constant flow has no
/// touchdown: it succeeds when it flies to the time limit.
fn fly(sc: &Scenario, out: Option<PathBuf>, figure: bool, mcap: bool) -> Result<Outcome, CliError> {
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
    let fly = || {
        let mut rows = Vec::new();
        let summary = ofsim::sim::run(sc, Some(&mut rows));
        let provenance = ofsim::provenance::Provenance::of(sc);
        let mcap = mcap
            .then(|| {
                ofcli::mcap_out::to_mcap(&ofcli::mcap_out::Flight {
                    rows: &rows,
                    vision: &[],
                    frames: &[],
                    camera: sc.camera,
                })
            })
            .transpose()
            .map_err(CliError::output)?;
        let run = run_folder::Flown {
            summary,
            rows,
            vision: Vec::new(),
            provenance,
            mcap,
        };
        Ok((run, ()))
    };
    let fig = |rows: &[_], _: &()| {
        figure.then(|| Figure {
            stem: "position_velocity",
            title: sc.name.clone(),
            panels: position_velocity_panels(rows),
        })
    };
    let (s, ()) = run_folder::fly_into(&out, fly, fig)?;
    run_folder::print_summary(&s)?;
    eprintln!("ofsim: wrote {}", out.display());
    let constant_flow_ok = sc.controller.mode == ofcore::controller::Mode::ConstantFlow
        && s.exit == ofsim::sim::ExitStatus::Timeout;
    Ok(Outcome::from_ok(s.landed_safely() || constant_flow_ok))
}

fn sweep(
    sc: &Scenario,
    path: &Path,
    out: &Path,
    shard: Shard,
    figure: bool,
    quiet: bool,
) -> Result<Outcome, CliError> {
    let spec = sc
        .sweep
        .ok_or_else(|| CliError::refused(format!("{}: no [sweep] table", path.display())))?;
    let t0 = std::time::Instant::now();
    let bar = ofcli::progress::bar(spec.len().div_ceil(shard.n) as u64, "starts", !quiet);
    let rows = run_sweep(sc, &spec, shard, &|| bar.inc(1));
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    write_rows(out, &rows).map_err(CliError::output)?;
    let inside = rows.iter().filter(|r| r.in_domain()).count();
    eprintln!(
        "ofsim: {} starts in {secs:.2} s ({:.0} runs/s); {inside} kept the target in view and landed; wrote {}",
        rows.len(),
        rows.len() as f64 / secs,
        out.display()
    );
    if figure && shard == Shard::ALL {
        let pts: Vec<_> = rows
            .iter()
            .map(|r| (r.x0_ned_m, r.y0_ned_m, r.in_domain()))
            .collect();
        plot::fov_domain(&out.with_extension(""), &sc.name, &pts)?;
    }
    Ok(Outcome::Success)
}

fn merge_parts(
    parts: &[PathBuf],
    out: &Path,
    scenario: Option<&Path>,
) -> Result<Outcome, CliError> {
    let expected = match scenario {
        Some(p) => Some(
            load(p, &[])?
                .sweep
                .ok_or_else(|| CliError::refused(format!("{}: no [sweep] table", p.display())))?
                .len(),
        ),
        None => None,
    };
    let refs: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
    let rows = merge(&refs, expected).map_err(CliError::refused)?;
    write_rows(out, &rows).map_err(CliError::output)?;
    eprintln!("ofsim: merged {} starts into {}", rows.len(), out.display());
    Ok(Outcome::Success)
}

/// The repository's scenario folder, found from the binary's build (so that `report` works from
/// any directory of a checkout), else `data/scenarios` of the current directory.
fn default_scenarios() -> PathBuf {
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios");
    built
        .canonicalize()
        .unwrap_or_else(|_| PathBuf::from("data/scenarios"))
}

fn write_report(scenarios: Option<PathBuf>, out: &Path, quiet: bool) -> Result<Outcome, CliError> {
    let t0 = std::time::Instant::now();
    let scenarios = scenarios.unwrap_or_else(default_scenarios);
    let stage = StagedDir::create(out)?;
    let checks = ofcli::report::report(&scenarios, stage.path(), !quiet)?;
    let md = std::fs::read_to_string(stage.path().join("summary.md")).map_err(CliError::output)?;
    stage.commit()?;
    println!("{md}");
    eprintln!(
        "ofsim: report in {} ({:.1} s)",
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(Outcome::from_ok(checks.iter().all(|c| c.passes())))
}

fn run_campaign(scenario: &Path, runs: u64, args: &CampaignArgs) -> Result<Outcome, CliError> {
    let sc = load_for_sim(scenario, &args.overrides)?;
    let profiles = profiles(&args.profiles);
    if let Some(i) = args.replay {
        let p = *profiles
            .first()
            .ok_or_else(|| CliError::refused("--replay needs one profile"))?;
        let level = args.level.unwrap_or(p.default_level());
        let run_sc = run_scenario(&sc, p, level, i)?;
        let dir = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("runs/replay-{p}-{i}")));
        return fly(&run_sc, Some(dir), true, args.mcap);
    }
    if let Some(o) = &args.out {
        ofio::output::check_file_target(o)?;
    }
    let plan = Plan {
        base: &sc,
        replay_prefix: format!("ofsim campaign {}{}", scenario.display(), args.set_suffix()),
        runs,
        shard: args.shard,
    };
    let result = ofcli::campaigns::campaigns(&plan, &profiles, args, "ofsim", &|run_sc| {
        ofsim::sim::run(run_sc, None)
    })?;
    let provenance = ofsim::provenance::Provenance::of(&sc);
    ofcli::campaigns::write(&result, args.out.as_deref(), &provenance)?;
    Ok(Outcome::Success)
}

/// The most seeds and natural frequencies of an attitude sweep.
const MAX_ATTITUDE_SEEDS: u64 = 10_000;
const MAX_ATTITUDE_OMEGAS: usize = 100;

fn attitude_sweep(sc: &Scenario, omegas: &[f64], seeds: u64) -> Result<Outcome, CliError> {
    if !(1..=MAX_ATTITUDE_SEEDS).contains(&seeds) {
        return Err(CliError::refused(format!(
            "--seeds must be 1 to {MAX_ATTITUDE_SEEDS}, not {seeds}"
        )));
    }
    let ok = |w: &f64| *w > 0.0 && *w <= 1000.0;
    if omegas.is_empty() || omegas.len() > MAX_ATTITUDE_OMEGAS || !omegas.iter().all(ok) {
        return Err(CliError::refused(format!(
            "--omegas must be 1 to {MAX_ATTITUDE_OMEGAS} natural frequencies in (0, 1000] rad/s"
        )));
    }
    let seeds: Vec<u64> = (1..=seeds).collect();
    let (slowest, table) = ofcli::report::attitude_sweep(sc, omegas, &seeds);
    for (w, n) in &table {
        println!(
            "omega_n {w:5.1} rad/s: {n}/{} seeds landed under 0.5 m/s",
            seeds.len()
        );
    }
    println!("slowest that lands every seed (and every faster one): {slowest:?} rad/s");
    Ok(Outcome::Success)
}
