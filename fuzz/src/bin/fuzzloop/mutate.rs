//! Mutations of `.fsa` text for the loop: character replacements, range
//! deletions and duplications, token splices from other corpus files,
//! identifier swaps, numeric literal tweaks and line shuffles. All work on
//! char boundaries, so every input is valid UTF-8 (what the CLI accepts).

use rand::Rng as _;
use rand_xoshiro::Xoshiro256PlusPlus as R;

/// Inputs are kept below this size (the seeds are at most ~40 KB).
const MAX_LEN: usize = 64 * 1024;

/// Characters worth dropping in: structure, line ends (a lone CR too),
/// escapes, a BOM, multi-byte letters.
const CHARS: &[&str] = &[
    "\r", "\n", "\t", " ", "\"", "\\", "é", "→", "\u{feff}", "{", "}", "(", ")", "[", "]", ",",
    ".", ":", "-", "?", "??", "|", "/", "//", "/*", "*", "=", "==", "!", "<", ">", "..", "0", "_",
    "\r\n", "\u{0}", "\u{7f}", "'",
];

/// Numbers at the edges: the vector bound, u32/i64/u64 limits, floats that
/// overflow or lose precision, forms the grammar may or may not take.
const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "-1",
    "255",
    "256",
    "257",
    "1000",
    "65535",
    "65536",
    "65537",
    "100000",
    "1000000",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "1e308",
    "1e309",
    "-1e309",
    "1e-320",
    "0.0",
    "-0.0",
    "0.5",
    "1.0e3",
    "1e",
    "1.",
    ".5",
    "00",
    "0x10",
    "1_000",
    "3.4028235e38",
    "1.7976931348623157e308",
];

/// The words keywords and builtins are made of, for identifier swaps.
const WORDS: &[&str] = &[
    "use",
    "const",
    "type",
    "fn",
    "world",
    "slot",
    "skill",
    "model",
    "reward",
    "evolve",
    "fsa",
    "let",
    "else",
    "if",
    "return",
    "reject",
    "reads",
    "writes",
    "exit",
    "start",
    "state",
    "limit",
    "in",
    "true",
    "false",
    "real",
    "int",
    "bool",
    "std",
    "ctrnn",
    "rbf_classifier",
    "random_unit",
    "uniform",
    "settle",
    "success",
    "failure",
    "timeout",
    "fault",
    "hidden",
    "centers",
    "inputs",
    "outputs",
    "weights",
    "steps",
    "data",
    "classes",
    "for",
    "break",
    "continue",
    "len",
    "sum",
    "argmin",
    "argmax",
    "any",
    "all",
    "dot",
    "norm",
    "round",
    "uniform_int",
];

/// The corpus's tokens, for splices and swaps.
pub struct Dict {
    idents: Vec<String>,
    /// Runs of 1..8 tokens cut from the seeds.
    chunks: Vec<String>,
}

/// Byte ranges of tokens: identifiers, numbers, strings, comments, single chars.
pub fn tokens(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
        } else if c.is_ascii_digit() {
            while i < b.len()
                && (b[i].is_ascii_alphanumeric() || b[i] == b'.' && b.get(i + 1) != Some(&b'.'))
            {
                i += 1;
            }
        } else if c == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                i += 1;
            }
            i = (i + 1).min(b.len());
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else {
            i += 1;
            while i < b.len() && !text.is_char_boundary(i) {
                i += 1;
            }
        }
        out.push((start, i));
    }
    out
}

impl Dict {
    pub fn new(seeds: &[String]) -> Dict {
        let mut idents = std::collections::BTreeSet::new();
        let mut chunks = Vec::new();
        for s in seeds {
            let toks = tokens(s);
            for &(a, b) in &toks {
                let t = &s[a..b];
                if t.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
                    idents.insert(t.to_string());
                }
            }
            // A chunk every few tokens keeps the dictionary small.
            for k in (0..toks.len()).step_by(7) {
                let n = 1 + (k * 31 + s.len()) % 8;
                if let Some(&(_, end)) = toks.get(k + n - 1) {
                    chunks.push(s[toks[k].0..end].to_string());
                }
            }
        }
        idents.extend(WORDS.iter().map(|w| w.to_string()));
        Dict {
            idents: idents.into_iter().collect(),
            chunks,
        }
    }
}

/// A random char boundary of `s` (0..=len).
fn boundary(s: &str, rng: &mut R) -> usize {
    let mut i = rng.random_range(0..=s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A random range of `s` of at most `max` bytes, on char boundaries.
fn range(s: &str, max: usize, rng: &mut R) -> (usize, usize) {
    let a = boundary(s, rng);
    let mut b = (a + rng.random_range(0..=max)).min(s.len());
    while !s.is_char_boundary(b) {
        b -= 1;
    }
    (a, b)
}

fn pick<'a>(xs: &'a [&'a str], rng: &mut R) -> &'a str {
    xs[rng.random_range(0..xs.len())]
}

/// One to four mutations of `base`.
pub fn mutate(base: &str, seeds: &[String], dict: &Dict, rng: &mut R) -> String {
    let mut s = base.to_string();
    let n = 1 + rng.random_range(0..4usize).min(rng.random_range(0..4usize));
    for _ in 0..n {
        once(&mut s, seeds, dict, rng);
        if s.len() > MAX_LEN {
            let mut cut = MAX_LEN;
            while !s.is_char_boundary(cut) {
                cut -= 1;
            }
            s.truncate(cut);
        }
    }
    s
}

fn once(s: &mut String, seeds: &[String], dict: &Dict, rng: &mut R) {
    let toks = tokens(s);
    match rng.random_range(0..10u32) {
        // A character (or a short piece) replaced or inserted.
        0 => {
            let (a, b) = range(s, 1, rng);
            s.replace_range(a..b, pick(CHARS, rng));
        }
        1 => {
            let a = boundary(s, rng);
            s.insert_str(a, pick(CHARS, rng));
        }
        // A range deleted, or duplicated elsewhere.
        2 => {
            let (a, b) = range(s, 64, rng);
            s.replace_range(a..b, "");
        }
        3 => {
            let (a, b) = range(s, 256, rng);
            let piece = s[a..b].to_string();
            let at = boundary(s, rng);
            s.insert_str(at, &piece);
        }
        // Tokens from another file, inserted at or replacing a token.
        4 | 5 if !dict.chunks.is_empty() => {
            let chunk = &dict.chunks[rng.random_range(0..dict.chunks.len())];
            if let Some(&(a, b)) = toks.get(rng.random_range(0..toks.len().max(1))) {
                let (a, b) = if rng.random_bool(0.5) { (a, b) } else { (a, a) };
                s.replace_range(a..b, &format!(" {chunk} "));
            } else {
                s.push_str(chunk);
            }
        }
        // An identifier swapped for another.
        6 => {
            let ids: Vec<_> = toks
                .iter()
                .filter(|(a, _)| s[*a..].starts_with(|c: char| c.is_ascii_alphabetic()))
                .collect();
            if let Some(&&(a, b)) = ids.get(rng.random_range(0..ids.len().max(1))) {
                let w = &dict.idents[rng.random_range(0..dict.idents.len())];
                s.replace_range(a..b, w);
            }
        }
        // A number replaced by an edge value.
        7 => {
            let nums: Vec<_> = toks
                .iter()
                .filter(|(a, _)| s.as_bytes()[*a].is_ascii_digit())
                .collect();
            if let Some(&&(a, b)) = nums.get(rng.random_range(0..nums.len().max(1))) {
                s.replace_range(a..b, pick(NUMBERS, rng));
            } else {
                let a = boundary(s, rng);
                s.insert_str(a, pick(NUMBERS, rng));
            }
        }
        // Whole lines: one duplicated, deleted, or copied from another seed.
        8 => {
            let lines: Vec<&str> = s.split_inclusive('\n').collect();
            if lines.is_empty() {
                return;
            }
            let k = rng.random_range(0..lines.len());
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            match rng.random_range(0..3u32) {
                0 => out.insert(k, lines[k].to_string()),
                1 => {
                    out.remove(k);
                }
                _ => {
                    let other = &seeds[rng.random_range(0..seeds.len())];
                    let ol: Vec<&str> = other.split_inclusive('\n').collect();
                    if !ol.is_empty() {
                        let j = rng.random_range(0..ol.len());
                        let len = rng.random_range(1..=8usize).min(ol.len() - j);
                        for (d, l) in ol[j..j + len].iter().enumerate() {
                            out.insert(k + d, l.to_string());
                        }
                    }
                }
            }
            *s = out.concat();
        }
        // Two tokens swapped.
        _ => {
            if toks.len() >= 2 {
                let i = rng.random_range(0..toks.len() - 1);
                let (a, b) = toks[i];
                let (c, d) = toks[i + 1];
                let (x, y) = (s[a..b].to_string(), s[c..d].to_string());
                s.replace_range(c..d, &x);
                s.replace_range(a..b, &y);
            }
        }
    }
}
