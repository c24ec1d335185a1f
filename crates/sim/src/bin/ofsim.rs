//! `ofsim`: fly scenarios, sweep starts, merge sweep shards, write the paper's report.
//!
//! ```text
//! ofsim fly data/scenarios/tracking.toml --out runs/tracking [--set controller.k_p_m_s=3]
//! ofsim sweep data/scenarios/fov_domain.toml --out fov.csv [--shard 0/4]
//! ofsim merge fov-0.csv fov-1.csv ... --out fov.csv --scenario data/scenarios/fov_domain.toml
//! ofsim report --out report
//! ofsim attitude-sweep data/scenarios/noisy_tracking.toml --omegas 6,8,10,12 --seeds 16
//! ```

use clap::{Parser, Subcommand};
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
        /// Output folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scenario value: KEY=VALUE (TOML syntax), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Skip the figure.
        #[arg(long)]
        no_plots: bool,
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
        shard: String,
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
        /// Folder of the scenario files.
        #[arg(long, default_value = "data/scenarios")]
        scenarios: PathBuf,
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
        campaign: ofsim::campaign::CampaignArgs,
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

fn load(path: &Path, overrides: &[String]) -> Result<Scenario, String> {
    Scenario::load(path, &ofsim::scenario::parse_set_args(overrides)?).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ofsim: {e}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> Result<ExitCode, String> {
    match Cli::parse().cmd {
        Cmd::Fly {
            scenario,
            out,
            overrides,
            no_plots,
        } => {
            let sc = load(&scenario, &overrides)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
            let (s, rows) = ofsim::report::fly_and_write(&sc, &out)?;
            if !no_plots {
                ofsim::plot::panels(
                    &out.join("position_velocity"),
                    &sc.name,
                    &ofsim::report::position_velocity_panels(&rows),
                )?;
            }
            println!(
                "{}",
                serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
            );
            eprintln!("ofsim: wrote {}", out.display());
            Ok(
                if s.exit == ofsim::sim::ExitStatus::Landed
                    || sc.controller.mode == ofsim::scenario::ModeSpec::ConstantFlow
                {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::from(1)
                },
            )
        }
        Cmd::Sweep {
            scenario,
            out,
            shard,
            overrides,
            plot,
            quiet,
        } => {
            let sc = load(&scenario, &overrides)?;
            let spec = sc
                .sweep
                .ok_or_else(|| format!("{}: no [sweep] table", scenario.display()))?;
            let shard = Shard::parse(&shard)?;
            let t0 = std::time::Instant::now();
            let rows = run_sweep(&sc, &spec, shard, !quiet);
            let secs = t0.elapsed().as_secs_f64();
            write_rows(&out, &rows)?;
            let inside = rows.iter().filter(|r| r.in_domain()).count();
            eprintln!(
                "ofsim: {} starts in {secs:.2} s ({:.0} runs/s); {inside} kept the target in view and landed; wrote {}",
                rows.len(),
                rows.len() as f64 / secs,
                out.display()
            );
            if plot && shard == Shard::ALL {
                let pts: Vec<_> = rows
                    .iter()
                    .map(|r| (r.x0_ned_m, r.y0_ned_m, r.in_domain()))
                    .collect();
                ofsim::plot::fov_domain(&out.with_extension(""), &sc.name, &pts)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Merge {
            parts,
            out,
            scenario,
        } => {
            let expected = match scenario {
                Some(p) => Some(
                    load(&p, &[])?
                        .sweep
                        .ok_or("the scenario has no [sweep] table")?
                        .len(),
                ),
                None => None,
            };
            let refs: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
            let rows = merge(&refs, expected)?;
            write_rows(&out, &rows)?;
            eprintln!("ofsim: merged {} starts into {}", rows.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Report {
            scenarios,
            out,
            quiet,
        } => {
            let t0 = std::time::Instant::now();
            let checks = ofsim::report::report(&scenarios, &out, !quiet)?;
            let md = std::fs::read_to_string(out.join("summary.md")).map_err(|e| e.to_string())?;
            println!("{md}");
            eprintln!(
                "ofsim: report in {} ({:.1} s)",
                out.display(),
                t0.elapsed().as_secs_f64()
            );
            Ok(if checks.iter().all(|c| c.agrees) {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Cmd::Campaign {
            scenario,
            runs,
            campaign:
                ofsim::campaign::CampaignArgs {
                    profiles,
                    level,
                    levels,
                    replay,
                    out,
                    quiet,
                },
        } => {
            use ofsim::campaign::{
                campaigns_with, profiles_named, report, run_scenario, write_json,
            };
            let sc = load(&scenario, &[])?;
            let profiles = profiles_named(&profiles)?;
            if let Some(i) = replay {
                let p = profiles.first().ok_or("--replay needs one profile")?;
                let run_sc = run_scenario(&sc, p, level.unwrap_or(p.default_level), i);
                let dir =
                    out.unwrap_or_else(|| PathBuf::from(format!("runs/replay-{}-{i}", p.name)));
                let (s, rows) = ofsim::report::fly_and_write(&run_sc, &dir)?;
                ofsim::plot::panels(
                    &dir.join("position_velocity"),
                    &format!("{} run {i}", p.name),
                    &ofsim::report::position_velocity_panels(&rows),
                )?;
                println!(
                    "{}",
                    serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
                );
                return Ok(ExitCode::SUCCESS);
            }
            let replay_prefix = format!("ofsim campaign {}", scenario.display());
            let rows = campaigns_with(
                &sc,
                &replay_prefix,
                &profiles,
                level,
                &levels,
                runs,
                !quiet,
                "ofsim",
                |run_sc| ofsim::sim::run(run_sc, None),
            );
            print!("{}", report(&rows));
            if let Some(o) = out {
                write_json(&o, &rows)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::AttitudeSweep {
            scenario,
            omegas,
            seeds,
        } => {
            let sc = load(&scenario, &[])?;
            let seeds: Vec<u64> = (1..=seeds).collect();
            let (slowest, table) = ofsim::report::attitude_sweep(&sc, &omegas, &seeds);
            for (w, n) in &table {
                println!(
                    "omega_n {w:5.1} rad/s: {n}/{} seeds landed under 0.5 m/s",
                    seeds.len()
                );
            }
            println!("slowest that lands every seed (and every faster one): {slowest:?} rad/s");
            Ok(ExitCode::SUCCESS)
        }
    }
}
