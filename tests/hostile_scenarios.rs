//! Every shipped scenario, mutated as a hand edit or a corrupt file would (a number replaced by
//! an edge value, a line deleted or doubled, the text cut short, a byte changed), is refused
//! with an error that names its file, or flies to an exit with finite figures: never a panic,
//! never a NaN in the summary.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use ofsim::scenario::Scenario;
use ofsim::sim::{run, Summary};
use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use rand_xoshiro::SplitMix64;
use std::path::PathBuf;

/// Values a number of a scenario is replaced by.
const EDGES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "-0.0",
    "1e-320",
    "-1",
    "1e9",
    "-1e9",
    "4294967296",
    "\"\"",
    "[]",
    "[1e308, 1e308, 1e308]",
    "true",
];

/// Mutations of each scenario.
const PER_SCENARIO: u64 = 40;

/// The test's own draws (SplitMix64, rand_xoshiro's), the same every run.
struct Draws(SplitMix64);

impl Draws {
    fn new(seed: u64) -> Self {
        Self(SplitMix64::seed_from_u64(seed))
    }

    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }
}

/// The byte ranges of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if !starts {
            i += 1;
            continue;
        }
        let s = i;
        i += 1;
        while i < b.len()
            && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'_'))
        {
            i += 1;
        }
        out.push((s, i));
    }
    out
}

/// One mutation of `text`.
fn mutate(text: &str, d: &mut Draws) -> String {
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return text.to_owned();
    }
    match d.below(5) {
        0 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return text.to_owned();
            }
            let (a, b) = nums[d.below(nums.len())];
            format!(
                "{}{}{}",
                &text[..a],
                EDGES[d.below(EDGES.len())],
                &text[b..]
            )
        }
        1 => {
            let k = d.below(lines.len());
            let kept: Vec<&str> = lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, l)| *l)
                .collect();
            kept.join("\n")
        }
        2 => {
            let k = d.below(lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.insert(k, lines[k]);
            out.join("\n")
        }
        3 => {
            let mut cut = d.below(text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_owned()
        }
        _ => {
            let mut bytes = text.as_bytes().to_vec();
            let k = d.below(bytes.len());
            bytes[k] = (d.0.next_u64() & 0x7f) as u8;
            String::from_utf8_lossy(&bytes).into_owned()
        }
    }
}

/// Every figure of `s` a number (not NaN, not infinite) where it is given.
fn finite(s: &Summary) -> bool {
    let given = [
        s.impact_speed_m_s,
        s.landing_error_m,
        s.min_obstacle_distance_m,
        s.min_obstacle_clearance_m,
    ];
    [
        s.flight_time_s,
        s.time_inside_influence_s,
        s.max_tilt_rad,
        s.max_speed_m_s,
    ]
    .iter()
    .chain(given.iter().flatten())
    .all(|v| v.is_finite())
}

fn shipped() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        // The scenarios the simulator flies alone (the vision ones need ofloop's estimator).
        .filter(|(name, text)| Scenario::from_toml(text, name, &[]).is_ok())
        .collect()
}

#[test]
fn mutated_scenarios_are_refused_by_name_or_fly_to_a_finite_end() {
    let scenarios = shipped();
    assert!(scenarios.len() >= 10, "{} scenarios", scenarios.len());
    let (mut refused, mut flown) = (0, 0);
    for (k, (name, text)) in scenarios.iter().enumerate() {
        let mut d = Draws::new(k as u64);
        for m in 0..PER_SCENARIO {
            let mut t = mutate(text, &mut d);
            if m % 3 == 0 {
                t = mutate(&t, &mut d);
            }
            match Scenario::from_toml(&t, name, &[]) {
                Err(e) => {
                    refused += 1;
                    assert!(e.to_string().starts_with(name.as_str()), "{name} #{m}: {e}");
                }
                Ok(sc) => {
                    flown += 1;
                    let s = run(&sc, None);
                    assert!(finite(&s), "{name} #{m}: {s:?}\n{t}");
                }
            }
        }
    }
    eprintln!(
        "{} scenarios: refused {refused}, flown {flown}",
        scenarios.len()
    );
    // The mutations reach both sides.
    assert!(
        refused > 100 && flown > 50,
        "refused {refused}, flown {flown}"
    );
}
