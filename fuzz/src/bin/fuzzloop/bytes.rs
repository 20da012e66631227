//! The loop for the byte-level targets (`run --target NAME`, `fsac_fuzz::targets`):
//! byte mutations of the target's seeds (bit flips, bytes from an edge-case
//! table, range deletions and duplications, splices between seeds, numbers
//! at the limits), each input checked by the target's property. The same
//! findings, watchdog and statistics as the `.fsa` loop.

use crate::{hash, record_finding, Opts, Progress, Stats};
use fsac_fuzz::targets::Target;
use rand::Rng as _;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus as R;
use std::collections::BTreeMap;
use std::fs;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Inputs are kept below this size; the targets' own bounds (line and frame
/// limits) are tested with the long-input mutation, which writes a size, not bytes.
const MAX_LEN: usize = 64 * 1024;

/// Pieces worth dropping in: line and frame ends, JSON and XML structure,
/// escapes (a lone surrogate among them), invalid UTF-8, numbers at the limits.
const PIECES: &[&[u8]] = &[
    b"\n",
    b"\r\n",
    b"\r",
    b"\0",
    b"\"",
    b"\\",
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"<",
    b">",
    b"&",
    b"--",
    b"\"\"\"",
    b"\\ud800",
    b"\\udfff",
    b"\\u0000",
    b"\xff",
    b"\xc3",
    b"\xed\xa0\x80",
    b"Content-Length: ",
    b"Content-Length: 18446744073709551615\r\n\r\n",
    b"Content-Length: 100000000000\r\n\r\n",
    b"\r\n\r\n",
    b"null",
    b"true",
    b"false",
    b"-0",
    b"1e309",
    b"-1e309",
    b"0.5",
    b"4294967296",
    b"9223372036854775808",
    b"NaN",
    b"Infinity",
    b"\"id\":",
    b"\"method\":",
    b"\"params\":",
    b"\"result\":",
];

pub fn bytes_loop(
    o: &Opts,
    t: &Target,
    progress: &Progress,
    epoch: Instant,
    current: &Path,
) -> Stats {
    let mut seeds = (t.seeds)();
    for dir in &o.corpus {
        for p in fsac_fuzz::files_below(dir, &[""]) {
            if let Ok(b) = fs::read(p) {
                seeds.push(b);
            }
        }
    }
    if seeds.is_empty() {
        seeds.push(Vec::new());
    }
    let mut rng = R::seed_from_u64(o.seed);
    let mut found: BTreeMap<String, u32> = BTreeMap::new();
    let mut stats = Stats::default();
    let mut cur = fs::File::create(current).ok();
    let last_panic = crate::keep_panic_messages();
    let deadline = epoch + Duration::from_secs(o.secs.min(u64::MAX / 4));
    let timeout = Duration::from_millis(o.timeout_ms);
    let mut last_report = Instant::now();
    let mut i = 0u64;
    while stats.execs < o.execs && Instant::now() < deadline {
        i += 1;
        let base = &seeds[rng.random_range(0..seeds.len())];
        let input = mutate(base, &seeds, &mut rng);
        if let Some(f) = cur.as_mut() {
            let _ = f.seek(SeekFrom::Start(0));
            let _ = f.set_len(0);
            let _ = f.write_all(&input);
        }
        progress.started_ms.store(
            epoch.elapsed().as_millis() as u64,
            std::sync::atomic::Ordering::Relaxed,
        );
        progress
            .index
            .store(i, std::sync::atomic::Ordering::Relaxed);
        let start = Instant::now();
        let result = std::panic::catch_unwind(|| (t.property)(&input));
        let took = start.elapsed();
        stats.execs += 1;
        let mut finding: Option<(&str, String)> = match result {
            Ok(Ok(())) => None,
            Ok(Err(why)) => Some(("violation", why)),
            Err(_) => Some((
                "panic",
                last_panic.lock().map(|m| m.clone()).unwrap_or_default(),
            )),
        };
        if took > timeout {
            stats.slow += 1;
            finding.get_or_insert(("slow", format!("took {took:?} (budget {timeout:?})")));
        }
        if let Some((kind, why)) = finding {
            record_finding(&mut stats, &mut found, kind, &why, || {
                save(&o.findings, t.name, kind, &input, &why)
            });
        }
        if last_report.elapsed() > Duration::from_secs(30) {
            eprintln!(
                "seed {} target {} {:>9} execs findings {}",
                o.seed, t.name, stats.execs, stats.findings
            );
            println!("{}", stats.line());
            last_report = Instant::now();
        }
    }
    stats
}

/// Saves a finding as `DIR/TARGET-KIND-HASH.bin` with `why` beside it.
pub fn save(dir: &Path, target: &str, kind: &str, input: &[u8], why: &str) -> PathBuf {
    let _ = fs::create_dir_all(dir);
    let path = dir.join(format!(
        "{target}-{kind}-{}.bin",
        hash(&String::from_utf8_lossy(input))
    ));
    let _ = fs::write(&path, input);
    let _ = fs::write(path.with_extension("txt"), why);
    path
}

fn mutate(base: &[u8], seeds: &[Vec<u8>], rng: &mut R) -> Vec<u8> {
    let mut s = base.to_vec();
    let n = 1 + rng.random_range(0..4usize).min(rng.random_range(0..4usize));
    for _ in 0..n {
        once(&mut s, seeds, rng);
    }
    s.truncate(MAX_LEN);
    s
}

fn pos(s: &[u8], rng: &mut R) -> usize {
    rng.random_range(0..=s.len())
}

fn range(s: &[u8], max: usize, rng: &mut R) -> (usize, usize) {
    let a = pos(s, rng);
    let b = (a + rng.random_range(0..=max)).min(s.len());
    (a, b)
}

fn once(s: &mut Vec<u8>, seeds: &[Vec<u8>], rng: &mut R) {
    match rng.random_range(0..8u32) {
        0 if !s.is_empty() => {
            let i = rng.random_range(0..s.len());
            s[i] ^= 1 << rng.random_range(0..8u32);
        }
        1 if !s.is_empty() => {
            let i = rng.random_range(0..s.len());
            s[i] = rng.random();
        }
        2 => {
            let (a, b) = range(s, 64, rng);
            s.drain(a..b);
        }
        3 => {
            let (a, b) = range(s, 64, rng);
            let piece = s[a..b].to_vec();
            let at = pos(s, rng);
            s.splice(at..at, piece);
        }
        4 => {
            let other = &seeds[rng.random_range(0..seeds.len())];
            let (a, b) = range(other, 256, rng);
            let (c, d) = range(s, 64, rng);
            s.splice(c..d, other[a..b].iter().copied());
        }
        // A number in the input replaced by another (sizes, lengths, ids).
        5 => {
            let digits: Vec<usize> = (0..s.len()).filter(|&i| s[i].is_ascii_digit()).collect();
            if let Some(&i) = digits.get(rng.random_range(0..digits.len().max(1))) {
                let mut j = i;
                while j < s.len() && s[j].is_ascii_digit() {
                    j += 1;
                }
                let n: u64 = match rng.random_range(0..4u32) {
                    0 => rng.random_range(0..10),
                    1 => rng.random_range(0..100_000),
                    2 => u64::MAX,
                    _ => 1 << rng.random_range(0..64u32),
                };
                s.splice(i..j, n.to_string().into_bytes());
            }
        }
        _ => {
            let piece = PIECES[rng.random_range(0..PIECES.len())];
            let at = pos(s, rng);
            s.splice(at..at, piece.iter().copied());
        }
    }
}
