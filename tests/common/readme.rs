//! The README's sample outputs as goldens: each ```text block that starts with `$ COMMAND`
//! is what the commands in it print. `UPDATE_GOLDEN=1` rewrites the blocks from the runs.

/// The README, from the crate's root.
pub const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");

/// A ```text block of the README: its body (without the fences) and where the body lies.
#[derive(Clone, Debug)]
pub struct Block {
    pub body: String,
    pub start: usize,
    pub end: usize,
}

/// Every ```text block whose first line is a command (`$ …`), in order.
pub fn samples(readme: &str) -> Vec<Block> {
    let mut out = vec![];
    let mut at = 0;
    while let Some(i) = readme[at..].find("```text\n") {
        let start = at + i + "```text\n".len();
        let Some(j) = readme[start..].find("```\n") else { break };
        let end = start + j;
        let body = &readme[start..end];
        if body.starts_with("$ ") {
            out.push(Block { body: body.to_string(), start, end });
        }
        at = end + 3;
    }
    out
}

/// The text as compared: trailing spaces of each line dropped (a reader does not see them,
/// and an editor may strip them from the README).
pub fn visible(text: &str) -> String {
    text.lines().map(|l| format!("{}\n", l.trim_end())).collect()
}

/// Whether this run rewrites the goldens (`UPDATE_GOLDEN=1 cargo test`).
pub fn bless() -> bool {
    std::env::var_os("UPDATE_GOLDEN").is_some()
}

/// Replaces the body of the sample block that starts with `first_line` by `body`, in the
/// README on disk.
pub fn rewrite(first_line: &str, body: &str) {
    let readme = std::fs::read_to_string(PATH).unwrap();
    let b = samples(&readme)
        .into_iter()
        .find(|b| b.body.lines().next() == Some(first_line))
        .unwrap_or_else(|| panic!("no README block starts with {first_line:?}"));
    let new = format!("{}{}{}", &readme[..b.start], visible(body), &readme[b.end..]);
    std::fs::write(PATH, new).unwrap();
}
