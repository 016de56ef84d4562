//! Mutations of a model's tokens that keep its delimiters balanced (as
//! every macro input is): deleting, duplicating and swapping token trees,
//! putting random identifiers, numbers and punctuation in place of a
//! token, and deleting statements.

use proc_macro2::{Delimiter, Spacing, TokenStream, TokenTree};

/// A deterministic random number generator (SplitMix64).
pub struct Rng(u64);

impl Rng {
    /// The generator of case `case` of run `seed`.
    pub fn new(seed: u64, case: u64) -> Rng {
        let mut rng = Rng(seed ^ case.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        rng.next();
        rng
    }

    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

/// A token tree whose groups own their children, to edit in place.
#[derive(Clone, Debug)]
pub enum Node {
    /// A token as written, with the spacing to the next one.
    Token(String, Spacing),
    /// A delimited group.
    Group(Delimiter, Vec<Node>),
}

/// The trees of `tokens`.
pub fn nodes(tokens: TokenStream) -> Vec<Node> {
    tokens
        .into_iter()
        .map(|tree| match tree {
            TokenTree::Group(g) => Node::Group(g.delimiter(), nodes(g.stream())),
            TokenTree::Punct(p) => Node::Token(p.as_char().to_string(), p.spacing()),
            other => Node::Token(other.to_string(), Spacing::Alone),
        })
        .collect()
}

/// The source text of `nodes`.
pub fn text(nodes: &[Node]) -> String {
    let mut out = String::new();
    write(nodes, &mut out);
    out
}

fn write(nodes: &[Node], out: &mut String) {
    for node in nodes {
        match node {
            Node::Token(t, spacing) => {
                out.push_str(t);
                if *spacing == Spacing::Alone {
                    out.push(' ');
                }
            }
            Node::Group(d, children) => {
                let (open, close) = match d {
                    Delimiter::Parenthesis => ("(", ")"),
                    Delimiter::Brace => ("{ ", "} "),
                    Delimiter::Bracket => ("[", "]"),
                    Delimiter::None => ("", ""),
                };
                out.push_str(open);
                write(children, out);
                out.push_str(close);
            }
        }
    }
}

/// Identifiers a mutation may put in place of a token: the language's
/// keywords and functions, and names a model may or may not declare.
const IDENTIFIERS: [&str; 30] = [
    "x",
    "y",
    "zz",
    "der",
    "time",
    "var",
    "param",
    "model",
    "connector",
    "equations",
    "extends",
    "connect",
    "init",
    "start",
    "flow",
    "sin",
    "powi",
    "atan2",
    "if",
    "else",
    "self",
    "Self",
    "f64",
    "remove",
    "tag",
    "derivative",
    "replaces",
    "name",
    "R",
    "p",
];

/// Numbers, including ones the language rejects.
const NUMBERS: [&str; 14] = [
    "0",
    "1",
    "2",
    "0.0",
    "2.5",
    "1e999",
    "1e-320",
    "1u8",
    "2i32",
    "99999999999999999999",
    "0x10",
    "1_000",
    "3.",
    "-1",
];

const PUNCTUATION: [&str; 14] = [
    "+", "-", "*", "/", "=", ";", ",", ".", ":", "<", "!", "&&", "#", "?",
];

/// Applies one to three random mutations to `nodes`.
pub fn mutate(nodes: &mut Vec<Node>, rng: &mut Rng) {
    for _ in 0..1 + rng.below(3) {
        let mut groups = Vec::new();
        paths(nodes, &mut Vec::new(), &mut groups);
        let path = groups[rng.below(groups.len())].clone();
        let children = at(nodes, &path);
        if children.is_empty() {
            continue;
        }
        let k = rng.below(children.len());
        match rng.below(8) {
            0 => {
                children.remove(k);
            }
            1 => {
                let copy = children[k].clone();
                children.insert(k, copy);
            }
            2 => {
                let j = rng.below(children.len());
                children.swap(k, j);
            }
            3 => children[k] = token(rng.pick(&IDENTIFIERS)),
            4 => children[k] = token(rng.pick(&NUMBERS)),
            5 => children.insert(k, token(rng.pick(&PUNCTUATION))),
            _ => delete_statement(children, k),
        }
    }
}

fn token(text: &str) -> Node {
    Node::Token(text.to_owned(), Spacing::Alone)
}

/// Deletes the statement around position `k`: from after the `;` before
/// it through the `;` after it.
fn delete_statement(children: &mut Vec<Node>, k: usize) {
    let semicolon = |n: &Node| matches!(n, Node::Token(t, _) if t == ";");
    let start = children[..k]
        .iter()
        .rposition(semicolon)
        .map_or(0, |i| i + 1);
    let end = children[k..]
        .iter()
        .position(semicolon)
        .map_or(children.len(), |i| k + i + 1);
    children.drain(start..end);
}

/// The paths (child indices) of every group's contents, the top level first.
fn paths(nodes: &[Node], path: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    out.push(path.clone());
    for (i, node) in nodes.iter().enumerate() {
        if let Node::Group(_, children) = node {
            path.push(i);
            paths(children, path, out);
            path.pop();
        }
    }
}

fn at<'a>(nodes: &'a mut Vec<Node>, path: &[usize]) -> &'a mut Vec<Node> {
    match path.split_first() {
        None => nodes,
        Some((&i, rest)) => match &mut nodes[i] {
            Node::Group(_, children) => at(children, rest),
            Node::Token(..) => unreachable!("paths lead through groups"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::str::FromStr;

    #[test]
    fn mutants_are_deterministic_and_balanced() {
        let seed = "model M { var x(init = 1); equations { der(x) = -x; } }";
        let nodes = nodes(TokenStream::from_str(seed).unwrap());
        assert_eq!(
            text(&nodes),
            "model M { var x (init = 1 ); equations { der (x )= - x ; } } "
        );
        let mutant = |case| {
            let mut m = nodes.clone();
            mutate(&mut m, &mut Rng::new(7, case));
            text(&m)
        };
        for case in 0..200 {
            assert_eq!(mutant(case), mutant(case));
            let balanced = TokenStream::from_str(&mutant(case));
            assert!(balanced.is_ok(), "{}", mutant(case));
        }
        assert_ne!(mutant(1), mutant(2));
    }
}
