//! Did-you-mean: the closest declared name within a small, capped edit distance.
//!
//! The search is bounded: a candidate whose length differs from the name by more than the
//! edit budget is skipped, and the distance is computed only in the band of that width
//! (O(length · budget)), so a megabyte-long identifier costs no more than reading it.

/// The most edits a suggestion may need, however long the names.
const MAX_EDITS: usize = 3;

/// Edit distance (insertions, deletions, substitutions), in characters.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    banded(&a, &b, a.len().max(b.len())).unwrap_or(usize::MAX)
}

/// The edit distance if it is at most `max`, computed in the diagonal band |i − j| ≤ max.
fn banded(a: &[char], b: &[char], max: usize) -> Option<usize> {
    if a.len().abs_diff(b.len()) > max {
        return None;
    }
    let far = max + 1;
    // prev[j] = distance(a[..i], b[..j]); cells outside the band hold `far`.
    let mut prev: Vec<usize> = (0..=b.len()).map(|j| if j <= max { j } else { far }).collect();
    let mut cur = vec![far; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        let (lo, hi) = ((i + 1).saturating_sub(max), (i + 1 + max).min(b.len()));
        // The cell left of the band is out of reach (or the first column); the cells right
        // of it were never written.
        if lo == 0 {
            cur[0] = i + 1;
        } else {
            cur[lo - 1] = far;
        }
        let mut best = if lo == 0 { cur[0] } else { far };
        for j in lo.max(1)..=hi {
            let sub = prev[j - 1] + usize::from(*ca != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1).min(far);
            best = best.min(cur[j]);
        }
        if best > max {
            return None;
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    Some(prev[b.len()]).filter(|d| *d <= max)
}

/// The closest candidate within a small edit distance (or differing only in case), if any.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower: Vec<char> = name.to_lowercase().chars().collect();
    let mut best: Option<(usize, &'a str)> = None;
    for c in candidates {
        let budget = (c.chars().count().max(lower.len()) / 3).clamp(1, MAX_EDITS);
        if c.chars().count().abs_diff(lower.len()) > budget {
            continue;
        }
        let cl: Vec<char> = c.to_lowercase().chars().collect();
        let Some(d) = banded(&lower, &cl, budget) else { continue };
        if d == 0 && c == name {
            continue;
        }
        if best.is_none_or(|(bd, bc)| (d, c) < (bd, bc)) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn did_you_mean_finds_near_names_and_only_those() {
        assert_eq!(did_you_mean("eZZ", ["eG", "eZ", "eAlpha"]), Some("eZ"));
        assert_eq!(did_you_mean("ealpha", ["eG", "eAlpha"]), Some("eAlpha"));
        assert_eq!(did_you_mean("completely_else", ["eG", "eZ"]), None);
        assert_eq!(did_you_mean("eZ", ["eZ"]), None, "the name itself is no suggestion");
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
    }

    #[test]
    fn the_budget_is_capped_and_long_names_are_cheap() {
        let long = "x".repeat(200_000);
        let near = format!("{long}y");
        assert_eq!(did_you_mean(&long, [near.as_str(), "eZ"]), Some(near.as_str()));
        let far = format!("{long}yyyy");
        assert_eq!(did_you_mean(&long, [far.as_str()]), None, "four edits are past the cap");
        assert_eq!(banded(&['a', 'b'], &['b', 'a'], 1), None);
        assert_eq!(banded(&['a', 'b'], &['b', 'a'], 2), Some(2));
    }
}
