//! The worked example of `docs/adding-a-pass.md` is the vignette pass as it is in the tree, so
//! the page cannot describe code that no longer builds.

use std::path::Path;

fn read(path: &str) -> String {
    let full = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{}: {e}", full.display()))
}

/// The fenced code blocks of a Markdown text, in order (the text between the fences).
fn code_blocks(markdown: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in markdown.lines() {
        match (&mut current, line.starts_with("```")) {
            (None, true) => current = Some(String::new()),
            (Some(block), true) => {
                blocks.push(std::mem::take(block));
                current = None;
            }
            (Some(block), false) => {
                block.push_str(line);
                block.push('\n');
            }
            (None, false) => {}
        }
    }
    blocks
}

#[test]
fn adding_a_pass_shows_the_vignette_as_it_is_in_the_tree() {
    let blocks = code_blocks(&read("docs/adding-a-pass.md"));
    assert_eq!(
        blocks.len(),
        4,
        "the page's four steps, one code block each"
    );
    assert!(
        blocks[0] == read("shaders/vignette.frag"),
        "step 1 differs from shaders/vignette.frag"
    );
    assert!(
        blocks[1] == read("src/passes/vignette.rs"),
        "step 2 differs from src/passes/vignette.rs"
    );
    let passes = read("src/passes/mod.rs");
    for line in blocks[2].lines() {
        let code = line.split("//").next().unwrap().trim();
        if code.is_empty() {
            continue;
        }
        assert!(
            passes.lines().any(|l| l.trim() == code),
            "step 3: src/passes/mod.rs has no line `{code}`"
        );
    }
    assert!(
        read("src/frame/mod.rs").contains(&blocks[3]),
        "step 4: src/frame/mod.rs does not declare the pass as the page shows:\n{}",
        blocks[3]
    );
}
