//! "Did you mean" suggestions: the closest candidate by normalised edit distance.

/// Levenshtein distance over characters.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb {
                prev
            } else {
                1 + prev.min(cur).min(row[j])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a likely typo:
/// a case-only difference, or an edit distance of at most a third of the longer name.
pub fn similar<'a, I>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a str>,
{
    let lower = name.to_lowercase();
    let mut best: Option<(f64, &str)> = None;
    for cand in candidates {
        if cand == name || cand.is_empty() {
            continue;
        }
        let score = if cand.to_lowercase() == lower {
            0.0
        } else {
            let longest = cand.chars().count().max(name.chars().count()).max(1);
            distance(&lower, &cand.to_lowercase()) as f64 / longest as f64
        };
        // Ties keep the first candidate, so suggestions follow declaration order.
        if score <= 0.34 && best.is_none_or(|(s, _)| score < s) {
            best = Some((score, cand));
        }
    }
    best.map(|(_, c)| c.to_string())
}

/// `did you mean `x`?` for a help line, if some candidate is close.
pub fn did_you_mean<'a, I>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a str>,
{
    similar(name, candidates).map(|c| format!("did you mean `{c}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn close_names_are_suggested() {
        assert_eq!(
            similar("sucess", ["failure", "success"]),
            Some("success".into())
        );
        assert_eq!(similar("Pose", ["pose"]), Some("pose".into()));
        assert_eq!(similar("abc", ["xyz"]), None);
    }
}
