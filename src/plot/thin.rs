//! Thinning a long trace, row by row as it is read, to what a figure can show: memory and
//! the size of the figures stay bounded however long the run was.
//!
//! A trace of at most [`BUCKETS`] rows is kept whole. A longer one is cut into stretches of
//! `stride` rows (`stride` doubles each time the stretches pass [`BUCKETS`], so there are
//! between `BUCKETS / 2` and `BUCKETS` of them) and keeps, deterministically:
//! * every row that carries an event or changes the stack, the look-ahead or which camera
//!   fields are present (the activation graph and the event markers stay exact),
//! * the first and the last row,
//! * the first row of each stretch, and the row of the stretch where a constraint comes
//!   closest to its threshold (the largest `V / threshold`), so no thinned cost curve
//!   hides a crossing.

use super::data::{Row, TraceError};

/// The most stretches, and the longest trace drawn whole (rows).
pub const BUCKETS: usize = 4096;
/// The most rows that carry an event or change the stack (each one is drawn).
pub const MAX_MARKED: usize = 10_000;
/// The most bytes of row text kept for the figures.
pub const MAX_KEPT_BYTES: usize = 64 << 20;

/// What [`Thinner`] kept: `rows` of the trace's `read`, one stretch being `stride` rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thinning {
    pub read: usize,
    pub stride: usize,
}

impl Thinning {
    /// Was a row dropped?
    pub fn dropped(&self, kept: usize) -> bool {
        kept < self.read
    }
}

struct Entry {
    /// The row's place in the trace, from 0.
    idx: usize,
    marked: bool,
    /// The largest `V / threshold` of the row; none without constraints.
    score: Option<f64>,
    bytes: usize,
    row: Row,
}

/// What a marked row is compared on with the row before it.
#[derive(PartialEq)]
struct Shape {
    stack: Vec<String>,
    lookahead: Option<String>,
    camera: bool,
    image: Option<usize>,
    occluder: Option<usize>,
}

impl Shape {
    fn of(r: &Row) -> Shape {
        Shape {
            stack: r.stack.clone(),
            lookahead: r.lookahead.as_ref().map(|l| l.name.clone()),
            camera: r.camera.is_some(),
            image: r.image.as_ref().map(Vec::len),
            occluder: r.occluder.as_ref().map(Vec::len),
        }
    }

    /// Is `r` shaped like the row this was taken from (without cloning `r`'s stack)?
    fn same(&self, r: &Row) -> bool {
        self.stack == r.stack
            && self.lookahead.as_deref() == r.lookahead.as_ref().map(|l| l.name.as_str())
            && self.camera == r.camera.is_some()
            && self.image == r.image.as_ref().map(Vec::len)
            && self.occluder == r.occluder.as_ref().map(Vec::len)
    }
}

/// Receives the rows in order ([`Thinner::push`]) and keeps a bounded, deterministic subset.
pub struct Thinner {
    thresholds: Vec<f64>,
    stride: usize,
    seen: usize,
    kept: Vec<Entry>,
    /// The newest row, settled when the next one comes (the last row is always kept).
    newest: Option<Entry>,
    shape: Option<Shape>,
    marked: usize,
    bytes: usize,
    /// Where in `kept` the open stretch's peak row is.
    peak: Option<usize>,
}

impl Thinner {
    /// A thinner for rows whose constraints have these thresholds (the header's order).
    pub fn new(thresholds: Vec<f64>) -> Self {
        Thinner {
            thresholds,
            stride: 1,
            seen: 0,
            kept: vec![],
            newest: None,
            shape: None,
            marked: 0,
            bytes: 0,
            peak: None,
        }
    }

    /// One more row, `bytes` long in the trace, read from line `line`.
    pub fn push(&mut self, row: Row, bytes: usize, line: usize) -> Result<(), TraceError> {
        let reshaped = self.shape.as_ref().is_none_or(|s| !s.same(&row));
        if reshaped {
            self.shape = Some(Shape::of(&row));
        }
        let marked = reshaped || !row.events.is_empty();
        let score = self.score(&row);
        let entry = Entry { idx: self.seen, marked, score, bytes, row };
        self.seen += 1;
        match self.newest.replace(entry) {
            Some(e) => self.settle(e, line),
            None => Ok(()),
        }
    }

    /// The rows kept, in order, and what was kept of how many.
    pub fn finish(mut self) -> Result<(Vec<Row>, Thinning), TraceError> {
        if let Some(e) = self.newest.take() {
            self.add(e, 0)?;
        }
        let thinning = Thinning { read: self.seen, stride: self.stride };
        Ok((self.kept.into_iter().map(|e| e.row).collect(), thinning))
    }

    fn score(&self, r: &Row) -> Option<f64> {
        let ratio = |(c, th): (&super::data::ConstraintRow, Option<&f64>)| match th {
            Some(&th) if th > 0.0 => c.v / th,
            _ => c.v,
        };
        let th = self.thresholds.iter().map(Some).chain(std::iter::repeat(None));
        r.constraints.iter().zip(th).map(ratio).reduce(f64::max)
    }

    fn settle(&mut self, e: Entry, line: usize) -> Result<(), TraceError> {
        if e.marked {
            self.marked += 1;
            if self.marked > MAX_MARKED {
                return Err(too_much(
                    line,
                    format!(
                        "more than {MAX_MARKED} rows carry an event or change the stack, more than a figure can mark"
                    ),
                ));
            }
            return self.add(e, line);
        }
        while e.idx / self.stride >= BUCKETS {
            self.compact();
        }
        if e.idx.is_multiple_of(self.stride) {
            self.peak = None;
            return self.add(e, line);
        }
        let Some(score) = e.score else { return Ok(()) };
        let bucket = e.idx / self.stride;
        match self.peak {
            Some(p) if self.kept[p].idx / self.stride == bucket => {
                if self.kept[p].score.is_some_and(|s| score <= s) {
                    return Ok(());
                }
                // Keep the rows in order: the new peak goes last.
                let old = self.kept.remove(p);
                self.bytes -= old.bytes;
                self.peak = Some(self.kept.len());
                self.add(e, line)
            }
            _ => {
                self.peak = Some(self.kept.len());
                self.add(e, line)
            }
        }
    }

    fn add(&mut self, e: Entry, line: usize) -> Result<(), TraceError> {
        self.bytes += e.bytes;
        if self.bytes > MAX_KEPT_BYTES {
            let mib = MAX_KEPT_BYTES >> 20;
            return Err(too_much(line, format!("the rows to draw pass {mib} MiB (rows too long for a figure)")));
        }
        self.kept.push(e);
        Ok(())
    }

    /// Doubles the stretch: of each pair of stretches, the first row and the one peak stay.
    fn compact(&mut self) {
        self.stride *= 2;
        let stride = self.stride;
        let free = |e: &Entry| !e.marked && !e.idx.is_multiple_of(stride);
        // The peak of each stretch: the free row with the largest score (the first on a tie).
        let mut best: Vec<(usize, usize, f64)> = vec![];
        for e in self.kept.iter().filter(|e| free(e)) {
            let (bucket, Some(score)) = (e.idx / stride, e.score) else { continue };
            match best.last_mut() {
                Some(b) if b.0 == bucket => {
                    if score > b.2 {
                        *b = (bucket, e.idx, score);
                    }
                }
                _ => best.push((bucket, e.idx, score)),
            }
        }
        let winners: std::collections::HashSet<usize> = best.iter().map(|b| b.1).collect();
        self.kept.retain(|e| !free(e) || winners.contains(&e.idx));
        self.bytes = self.kept.iter().map(|e| e.bytes).sum();
        self.peak = self.kept.iter().rposition(free);
    }
}

fn too_much(line: usize, what: String) -> TraceError {
    TraceError::TooMuch { line, what }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::data::ConstraintRow;

    fn row(it: usize, v: f64, stack: &[&str]) -> Row {
        Row {
            it,
            t: it as f64 * 0.04,
            q: vec![0.0],
            stack: stack.iter().map(|s| s.to_string()).collect(),
            tasks: vec![],
            constraints: vec![ConstraintRow { name: "c".into(), v }],
            events: vec![],
            camera: None,
            image: None,
            occluder: None,
            lookahead: None,
        }
    }

    fn thin(n: usize, v: impl Fn(usize) -> f64, stack: impl Fn(usize) -> Vec<&'static str>) -> (Vec<Row>, Thinning) {
        let mut t = Thinner::new(vec![2.0]);
        for i in 0..n {
            t.push(row(i, v(i), &stack(i)), 100, i + 2).unwrap();
        }
        t.finish().unwrap()
    }

    #[test]
    fn a_short_trace_is_kept_whole() {
        let (rows, th) = thin(BUCKETS, |i| (i % 7) as f64, |_| vec!["a"]);
        assert_eq!(rows.len(), BUCKETS);
        assert!(!th.dropped(rows.len()));
    }

    #[test]
    fn a_long_trace_keeps_a_few_thousand_rows_the_first_the_last_the_changes_and_the_peaks() {
        let n = 100_003;
        let spike = 54_321;
        let v = |i: usize| if i == spike { 50.0 } else { 1.0 };
        let stack = |i: usize| if (40_000..40_005).contains(&i) { vec!["a"] } else { vec!["a", "b"] };
        let (rows, th) = thin(n, v, stack);
        assert_eq!(th.read, n);
        assert!(rows.len() >= BUCKETS / 2 && rows.len() <= 2 * BUCKETS + 10, "{} rows", rows.len());
        let its: Vec<usize> = rows.iter().map(|r| r.it).collect();
        assert!(its.windows(2).all(|w| w[0] < w[1]), "in order");
        assert_eq!((its[0], its[its.len() - 1]), (0, n - 1));
        assert!(its.contains(&40_000) && its.contains(&40_005), "the stack changes");
        assert!(its.contains(&spike), "the peak cost");
        // Deterministic.
        assert_eq!(its, thin(n, v, stack).0.iter().map(|r| r.it).collect::<Vec<_>>());
    }

    #[test]
    fn too_many_marked_rows_are_an_error_naming_the_limit() {
        let mut t = Thinner::new(vec![]);
        let err = (0..=MAX_MARKED + 1)
            .map(|i| t.push(row(i, 0.0, if i % 2 == 0 { &["a"] } else { &["b"] }), 10, i + 2))
            .find_map(Result::err)
            .expect("an error");
        assert!(err.to_string().contains(&MAX_MARKED.to_string()), "{err}");
    }
}
