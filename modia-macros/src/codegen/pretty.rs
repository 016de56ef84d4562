//! `Model::SOURCE`: the generated tokens as readable Rust, printed without
//! parsing them (a parser would recurse as deep as the code nests, and
//! generated code needs no second check).
//!
//! One statement or item per line, four spaces of indent per block, a
//! struct literal or an array of them with one field or element per line,
//! `#[doc = ".."]` as `///`, and spaces as rustfmt puts them in the code
//! this crate generates. The walk over nested groups keeps its own stack.

use proc_macro2::{Delimiter, Group, Literal, Spacing, TokenStream, TokenTree, token_stream};
use std::iter::Peekable;

/// The tokens as formatted source.
pub fn pretty(tokens: &TokenStream) -> String {
    let mut printer = Printer {
        out: String::new(),
        indent: 0,
        prev: Prev::LineStart,
        pending_break: false,
    };
    let mut stack = vec![Frame {
        tokens: tokens.clone().into_iter().peekable(),
        group: None,
        generics: 0,
        newline_after: false,
        commas: 0,
    }];
    while let Some(frame) = stack.last_mut() {
        let Some(tree) = frame.tokens.next() else {
            let frame = stack.pop().expect("the frame just read");
            if let Some((delimiter, layout)) = frame.group {
                printer.close(delimiter, layout);
                printer.pending_break |= frame.newline_after;
            }
            continue;
        };
        let lines = frame
            .group
            .is_none_or(|(_, layout)| layout == Layout::Lines);
        match tree {
            TokenTree::Group(group) => {
                let layout = layout(&group);
                printer.open(group.delimiter(), layout);
                stack.push(Frame {
                    tokens: group.stream().into_iter().peekable(),
                    group: Some((group.delimiter(), layout)),
                    generics: 0,
                    newline_after: false,
                    commas: 0,
                });
            }
            TokenTree::Ident(ident) => printer.word(&ident.to_string()),
            TokenTree::Literal(literal) => printer.literal(&literal),
            TokenTree::Punct(punct) => {
                let mut op = String::from(punct.as_char());
                let mut spacing = punct.spacing();
                while spacing == Spacing::Joint {
                    match frame.tokens.peek() {
                        Some(TokenTree::Punct(next)) if op != "'" => {
                            op.push(next.as_char());
                            spacing = next.spacing();
                            frame.tokens.next();
                        }
                        _ => break,
                    }
                }
                let attribute = matches!(
                    frame.tokens.peek(),
                    Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Bracket
                );
                if (op == "#" || op == "#!") && attribute {
                    let Some(TokenTree::Group(group)) = frame.tokens.next() else {
                        unreachable!("peeked a group");
                    };
                    if let Some(text) = doc_text(&group) {
                        printer.doc(&text);
                        continue;
                    }
                    let newline_after = lines && printer.at_line_start();
                    printer.punct(&op, &mut frame.generics);
                    printer.open(Delimiter::Bracket, Layout::Inline);
                    stack.push(Frame {
                        tokens: group.stream().into_iter().peekable(),
                        group: Some((Delimiter::Bracket, Layout::Inline)),
                        generics: 0,
                        newline_after,
                        commas: 0,
                    });
                    continue;
                }
                // A trailing comma inside a line goes, but for the one of a
                // 1-tuple `(y,)`, which is no tuple without it.
                let one_tuple = frame
                    .group
                    .is_some_and(|(d, _)| d == Delimiter::Parenthesis)
                    && frame.commas == 0;
                if op == "," && frame.tokens.peek().is_none() && !lines && !one_tuple {
                    continue;
                }
                if op == "," {
                    frame.commas += 1;
                }
                printer.punct(&op, &mut frame.generics);
                if op == ";" && lines {
                    printer.pending_break = true;
                }
                if op == "," && frame.group.is_some_and(|(_, l)| l == Layout::Items) {
                    printer.pending_break = true;
                }
            }
        }
    }
    printer.out.push('\n');
    printer.out
}

/// A group being printed.
struct Frame {
    tokens: Peekable<token_stream::IntoIter>,
    /// Its delimiter and layout; `None` for the whole stream.
    group: Option<(Delimiter, Layout)>,
    /// Open `<` of generic arguments.
    generics: usize,
    /// Whether a line break follows the group (an attribute on its own line).
    newline_after: bool,
    /// Commas printed so far in the group.
    commas: usize,
}

/// How a group's contents are laid out.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Layout {
    /// On the line of the group.
    Inline,
    /// A block: one statement or item per line.
    Lines,
    /// A struct literal or an array of them: one field or element per line.
    Items,
}

/// The kind of the last token printed, which decides the space before the next.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Prev {
    LineStart,
    Open(Delimiter),
    Close(Delimiter),
    /// An identifier; `keyword` for the keywords after which a group or
    /// `::` is not a call or a path continuation.
    Word {
        keyword: bool,
    },
    /// A literal or `?`: the end of an operand.
    Literal,
    /// A binary operator, `=`, `,`, `;` or `:`: a space follows.
    Spaced,
    /// A unary operator, `.`, `::`, `..`, a lifetime's `'`, `#`, a macro's
    /// `!` or `<` of generics: nothing follows before the next token.
    Tight,
    /// `>` closing generic arguments.
    GenericClose,
}

struct Printer {
    out: String,
    indent: usize,
    prev: Prev,
    /// A line break is due before the next token, unless it continues the
    /// line (`else`, `,`, `;`, `.`, `?`, a closing delimiter).
    pending_break: bool,
}

const KEYWORDS: [&str; 22] = [
    "if", "else", "match", "let", "mut", "in", "for", "while", "loop", "return", "as", "fn",
    "impl", "pub", "const", "static", "struct", "use", "where", "move", "dyn", "unsafe",
];

impl Printer {
    /// Breaks the line if one is due and `next` does not continue it, then
    /// puts a space if `space` says so.
    fn before(&mut self, next: &str, space: bool) {
        if self.pending_break {
            self.pending_break = false;
            let continues = matches!(next, "else" | "," | ";" | "." | "?" | ")" | "]");
            if !continues {
                self.newline();
                return;
            }
        }
        if space && self.prev != Prev::LineStart {
            self.out.push(' ');
        }
    }

    fn newline(&mut self) {
        while self.out.ends_with(' ') {
            self.out.pop();
        }
        self.out.push('\n');
        for _ in 0..self.indent {
            self.out.push_str("    ");
        }
        self.prev = Prev::LineStart;
    }

    /// Whether the token before an expression's start needs a space.
    fn space_before_operand(&self) -> bool {
        match self.prev {
            Prev::Open(d) => d == Delimiter::Brace,
            Prev::Tight | Prev::LineStart => false,
            _ => true,
        }
    }

    /// Whether the next token starts a line.
    fn at_line_start(&self) -> bool {
        self.prev == Prev::LineStart || self.pending_break
    }

    /// Whether the last token ends an operand, so an operator after it is binary.
    fn after_operand(&self) -> bool {
        match self.prev {
            Prev::Word { keyword } => !keyword,
            Prev::Literal | Prev::GenericClose => true,
            Prev::Close(d) => d != Delimiter::Brace,
            _ => false,
        }
    }

    fn word(&mut self, word: &str) {
        let space = self.space_before_operand();
        self.before(word, space);
        self.out.push_str(word);
        let keyword =
            KEYWORDS.contains(&word) || self.out[..self.out.len() - word.len()].ends_with('\'');
        self.prev = Prev::Word { keyword };
    }

    fn literal(&mut self, literal: &Literal) {
        let space = self.space_before_operand();
        let text = literal.to_string();
        self.before(&text, space);
        self.out.push_str(&text);
        self.prev = Prev::Literal;
    }

    fn punct(&mut self, op: &str, generics: &mut usize) {
        let operand = self.after_operand();
        let (space, prev) = match op {
            "," | ";" => (false, Prev::Spaced),
            ":" => (false, Prev::Spaced),
            "." | "?" => (
                false,
                if op == "." {
                    Prev::Tight
                } else {
                    Prev::Literal
                },
            ),
            ".." | "..=" => (false, Prev::Tight),
            "::" => (
                !matches!(
                    self.prev,
                    Prev::Word { keyword: false } | Prev::GenericClose
                ) && self.space_before_operand(),
                Prev::Tight,
            ),
            "'" | "#" | "#!" => (self.space_before_operand(), Prev::Tight),
            "!" if matches!(self.prev, Prev::Word { keyword: false }) => (false, Prev::Tight),
            "<" if matches!(self.prev, Prev::Word { keyword: false } | Prev::Tight) || !operand => {
                *generics += 1;
                let space = !matches!(self.prev, Prev::Word { .. } | Prev::Tight)
                    && self.space_before_operand();
                (space, Prev::Tight)
            }
            _ if *generics > 0 && op.chars().all(|c| c == '>') => {
                *generics = generics.saturating_sub(op.len());
                (false, Prev::GenericClose)
            }
            "-" | "!" | "&" | "*" | "&&" if !operand => (self.space_before_operand(), Prev::Tight),
            _ => (true, Prev::Spaced),
        };
        self.before(op, space);
        self.out.push_str(op);
        self.prev = prev;
    }

    fn open(&mut self, delimiter: Delimiter, layout: Layout) {
        let space = match delimiter {
            Delimiter::Parenthesis | Delimiter::Bracket => {
                !(matches!(
                    self.prev,
                    Prev::Word { keyword: false } | Prev::GenericClose
                ) || matches!(self.prev, Prev::Close(d) if d != Delimiter::Brace)
                    && delimiter == Delimiter::Bracket)
                    && self.space_before_operand()
            }
            Delimiter::Brace => self.prev != Prev::Open(Delimiter::Parenthesis),
            Delimiter::None => self.space_before_operand(),
        };
        let (open, _) = delimiters(delimiter);
        self.before(open, space);
        self.out.push_str(open);
        self.prev = Prev::Open(delimiter);
        if layout != Layout::Inline {
            self.indent += 1;
            self.pending_break = true;
        }
    }

    fn close(&mut self, delimiter: Delimiter, layout: Layout) {
        let (_, close) = delimiters(delimiter);
        if layout == Layout::Inline {
            let space = delimiter == Delimiter::Brace && self.prev != Prev::Open(delimiter);
            self.pending_break = false;
            if space {
                self.out.push(' ');
            }
        } else {
            self.indent -= 1;
            self.pending_break = false;
            self.newline();
        }
        self.out.push_str(close);
        self.prev = Prev::Close(delimiter);
        // A block ends its statement, unless `else`, `;`, `,` .. continue it.
        self.pending_break =
            layout == Layout::Lines || (layout == Layout::Items && delimiter == Delimiter::Brace);
    }

    fn doc(&mut self, text: &str) {
        if self.prev != Prev::LineStart {
            self.pending_break = false;
            self.newline();
        } else {
            self.before("///", false);
        }
        for (k, line) in text.split('\n').enumerate() {
            if k > 0 {
                self.newline();
            }
            self.out.push_str("///");
            self.out.push_str(line);
        }
        self.pending_break = true;
        self.prev = Prev::Spaced;
    }
}

fn delimiters(delimiter: Delimiter) -> (&'static str, &'static str) {
    match delimiter {
        Delimiter::Parenthesis => ("(", ")"),
        Delimiter::Brace => ("{", "}"),
        Delimiter::Bracket => ("[", "]"),
        Delimiter::None => ("", ""),
    }
}

/// Whether `group` holds statements or items of its own.
fn has_statements(group: &Group) -> bool {
    group.stream().into_iter().any(|tree| match &tree {
        TokenTree::Punct(p) => p.as_char() == ';',
        TokenTree::Ident(i) => matches!(
            i.to_string().as_str(),
            "fn" | "let" | "const" | "static" | "impl"
        ),
        _ => false,
    })
}

/// How `group` is laid out, from its own tokens and those of the blocks
/// right inside it (a block whose only statement is an `if` of blocks).
fn layout(group: &Group) -> Layout {
    let (mut statements, mut commas, mut braces) = (has_statements(group), 0, false);
    let mut empty = true;
    for tree in group.stream() {
        empty = false;
        match &tree {
            TokenTree::Punct(p) if p.as_char() == ',' => commas += 1,
            TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => {
                braces = true;
                statements |= group.delimiter() == Delimiter::Brace && has_statements(g);
            }
            _ => {}
        }
    }
    match group.delimiter() {
        _ if empty => Layout::Inline,
        Delimiter::Brace if statements => Layout::Lines,
        Delimiter::Brace if commas >= 3 => Layout::Items,
        Delimiter::Bracket if commas >= 2 && braces => Layout::Items,
        _ => Layout::Inline,
    }
}

/// The text of `[doc = "text"]`.
fn doc_text(attribute: &Group) -> Option<String> {
    let mut trees = attribute.stream().into_iter();
    match (trees.next(), trees.next(), trees.next(), trees.next()) {
        (
            Some(TokenTree::Ident(doc)),
            Some(TokenTree::Punct(eq)),
            Some(TokenTree::Literal(text)),
            None,
        ) if doc == "doc" && eq.as_char() == '=' => match syn::Lit::new(text) {
            syn::Lit::Str(s) => Some(s.value()),
            _ => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::quote;

    #[test]
    fn prints_items_statements_and_expressions_as_rustfmt_would() {
        let tokens = quote! {
            #[allow(unused)]
            impl ::modia_runtime::Model for M {
                const STATES: &'static [&'static str] = &["x", "y"];
                fn derivatives<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(
                    &self, time: T, states: &[T], ders: &mut [T],
                ) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
                    let states: &[T; 2] = ::modia_runtime::__private::fixed(states, "states")?;
                    #[doc = " der(x) = -x + 2"]
                    let der_x = (-x) + <T>::from(2.0) * ::modia_runtime::__private::sin(x);
                    let y = if ::modia_runtime::__private::value(time) < 1.0 { x } else { -y };
                    out[..2].copy_from_slice(states);
                    let b: ::modia_runtime::__private::TornBlock<T, 1, 2> = tear(&mut inner, !(a && b));
                    ders[0] = der_x;
                    Ok(())
                }
            }
        };
        let expected = r#"#[allow(unused)]
impl ::modia_runtime::Model for M {
    const STATES: &'static [&'static str] = &["x", "y"];
    fn derivatives<T: ::modia_runtime::Scalar, S: ::modia_runtime::Slots>(&self, time: T, states: &[T], ders: &mut [T]) -> ::core::result::Result<(), ::modia_runtime::ModelError> {
        let states: &[T; 2] = ::modia_runtime::__private::fixed(states, "states")?;
        /// der(x) = -x + 2
        let der_x = (-x) + <T>::from(2.0) * ::modia_runtime::__private::sin(x);
        let y = if ::modia_runtime::__private::value(time) < 1.0 { x } else { -y };
        out[..2].copy_from_slice(states);
        let b: ::modia_runtime::__private::TornBlock<T, 1, 2> = tear(&mut inner, !(a && b));
        ders[0] = der_x;
        Ok(())
    }
}
"#;
        assert_eq!(pretty(&tokens), expected);
    }

    #[test]
    fn prints_long_struct_literals_one_field_a_line_and_blocks_of_if() {
        let tokens = quote! {
            static S: Structure = Structure { name: "M", equations: &[E { a: 1 }, E { a: 2 }, E { a: 3 }], n: 1, m: 2 };
            fn f() { if a { b(); } else { c(); } }
        };
        let expected = "static S: Structure = Structure {
    name: \"M\",
    equations: &[
        E { a: 1 },
        E { a: 2 },
        E { a: 3 }
    ],
    n: 1,
    m: 2
};
fn f() {
    if a {
        b();
    } else {
        c();
    }
}
";
        assert_eq!(pretty(&tokens), expected);
    }

    #[test]
    fn nesting_and_length_need_no_recursion() {
        crate::stack::entry(|| {
            let mut tokens = quote!(x);
            for _ in 0..10_000 {
                tokens = quote!(f(#tokens));
            }
            let mut sum = quote!(x);
            for _ in 1..100_000 {
                sum.extend(quote!(+ x));
            }
            let text = pretty(&quote!(let y = #tokens; let z = #sum;));
            let nested = format!("{}x{}", "f(".repeat(10_000), ")".repeat(10_000));
            let long = vec!["x"; 100_000].join(" + ");
            assert_eq!(text, format!("let y = {nested};\nlet z = {long};\n"));
        });
    }
}
