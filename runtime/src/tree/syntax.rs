//! A span-keeping reader for the RON that tree files are written in. Every value carries the line and column
//! where it starts, so every later error can point at the exact place in the file. It never panics: any byte
//! sequence yields a value or a positioned error.

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// 1-based line and column (in characters), and the file they are in when the text was read from one.
/// The file travels with the position (rather than beside the tree) so that anything holding a node of an
/// included file — the validator's cross-tree checks, the executor — names the right file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Pos {
    pub line: u32,
    pub col: u32,
    pub file: Option<&'static Path>,
}

impl Pos {
    /// `file:line:col` when the position knows its file, else `line:col`.
    pub fn place(&self) -> String {
        match self.file {
            Some(file) => format!("{}:{self}", file.display()),
            None => self.to_string(),
        }
    }
}

/// A `'static` copy of `path`, made once per distinct path, so that [`Pos`] can stay `Copy`. The set only
/// grows by the tree files a process reads, which is few.
pub fn intern(path: &Path) -> &'static Path {
    static FILES: Mutex<BTreeSet<&'static Path>> = Mutex::new(BTreeSet::new());
    let mut files = FILES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(known) = files.get(path) {
        return known;
    }
    let leaked: &'static Path = Box::leak(PathBuf::from(path).into_boxed_path());
    files.insert(leaked);
    leaked
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// A RON value with its position.
#[derive(Clone, Debug, PartialEq)]
pub struct Ast {
    pub pos: Pos,
    pub kind: AstKind,
}

/// One argument of a `Name(...)` or `(...)`: named (`key: value`) or positional.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<(String, Pos)>,
    pub value: Ast,
}

#[derive(Clone, Debug, PartialEq)]
pub enum AstKind {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    /// A bare identifier: a node without arguments, or `None`.
    Ident(String),
    /// `Name(args)`, or `(args)` with an empty name.
    Call {
        name: String,
        args: Vec<Arg>,
    },
    List(Vec<Ast>),
    Map(Vec<(Ast, Ast)>),
}

impl AstKind {
    /// What the value is, for "expected X, found Y" messages.
    pub fn describe(&self) -> String {
        match self {
            AstKind::Bool(_) => "a bool".into(),
            AstKind::Int(_) => "an integer".into(),
            AstKind::Float(_) => "a float".into(),
            AstKind::Str(s) => format!("the string \"{s}\""),
            AstKind::Ident(n) => format!("`{n}`"),
            AstKind::Call { name, .. } if name.is_empty() => "a tuple".into(),
            AstKind::Call { name, .. } => format!("`{name}(...)`"),
            AstKind::List(_) => "a list".into(),
            AstKind::Map(_) => "a map".into(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub pos: Pos,
    pub message: String,
}

/// Nesting deeper than this is refused, so hostile input cannot overflow the stack.
const MAX_DEPTH: usize = 200;

/// Parses one RON value that fills the whole text (comments and whitespace aside).
pub fn parse(text: &str) -> Result<Ast, SyntaxError> {
    parse_with(text, None)
}

/// [`parse`], with every position (errors' too) naming `file`.
pub fn parse_file(text: &str, file: &Path) -> Result<Ast, SyntaxError> {
    parse_with(text, Some(intern(file)))
}

fn parse_with(text: &str, file: Option<&'static Path>) -> Result<Ast, SyntaxError> {
    let mut p = Parser {
        chars: text.chars().collect(),
        at: 0,
        line: 1,
        col: 1,
        depth: 0,
        file,
    };
    p.skip_blank()?;
    let value = p.value()?;
    p.skip_blank()?;
    if p.peek().is_some() {
        return Err(p.error("expected the end of the file after the top-level value"));
    }
    Ok(value)
}

struct Parser {
    chars: Vec<char>,
    at: usize,
    line: u32,
    col: u32,
    depth: usize,
    file: Option<&'static Path>,
}

impl Parser {
    fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            col: self.col,
            file: self.file,
        }
    }

    fn error(&self, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            pos: self.pos(),
            message: message.into(),
        }
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    fn peek_at(&self, offset: usize) -> Option<char> {
        self.chars.get(self.at + offset).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.at += 1;
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn skip_blank(&mut self) -> Result<(), SyntaxError> {
        loop {
            match (self.peek(), self.peek_at(1)) {
                (Some(c), _) if c.is_whitespace() => {
                    self.bump();
                }
                (Some('/'), Some('/')) => {
                    while let Some(c) = self.peek() {
                        if c == '\n' {
                            break;
                        }
                        self.bump();
                    }
                }
                (Some('/'), Some('*')) => {
                    let start = self.pos();
                    self.bump();
                    self.bump();
                    let mut nesting = 1;
                    while nesting > 0 {
                        match (self.peek(), self.peek_at(1)) {
                            (None, _) => {
                                return Err(SyntaxError {
                                    pos: start,
                                    message: "unterminated block comment".into(),
                                })
                            }
                            (Some('*'), Some('/')) => {
                                nesting -= 1;
                                self.bump();
                                self.bump();
                            }
                            (Some('/'), Some('*')) => {
                                nesting += 1;
                                self.bump();
                                self.bump();
                            }
                            _ => {
                                self.bump();
                            }
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn expect(&mut self, want: char, context: &str) -> Result<(), SyntaxError> {
        self.skip_blank()?;
        match self.peek() {
            Some(c) if c == want => {
                self.bump();
                Ok(())
            }
            Some(c) => Err(self.error(format!("expected `{want}` {context}, found `{c}`"))),
            None => Err(self.error(format!(
                "expected `{want}` {context}, found the end of the file"
            ))),
        }
    }

    fn value(&mut self) -> Result<Ast, SyntaxError> {
        self.skip_blank()?;
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.error(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        let result = self.value_inner();
        self.depth -= 1;
        result
    }

    fn value_inner(&mut self) -> Result<Ast, SyntaxError> {
        let pos = self.pos();
        let kind = match self.peek() {
            None => return Err(self.error("expected a value, found the end of the file")),
            Some('"') => AstKind::Str(self.string()?),
            Some('[') => {
                self.bump();
                let mut items = Vec::new();
                self.sequence(']', "to close the list", |p| {
                    items.push(p.value()?);
                    Ok(())
                })?;
                AstKind::List(items)
            }
            Some('{') => {
                self.bump();
                let mut entries = Vec::new();
                self.sequence('}', "to close the map", |p| {
                    let key = p.value()?;
                    p.expect(':', "between a map key and its value")?;
                    let value = p.value()?;
                    entries.push((key, value));
                    Ok(())
                })?;
                AstKind::Map(entries)
            }
            Some('(') => {
                self.bump();
                AstKind::Call {
                    name: String::new(),
                    args: self.args()?,
                }
            }
            Some(c) if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => self.number()?,
            Some(c) if c.is_alphabetic() || c == '_' => {
                let name = self.ident();
                if (name == "r" || name == "b") && matches!(self.peek(), Some('"' | '#')) {
                    return Err(SyntaxError { pos, message: "raw and byte strings are not supported in tree files; use a plain \"...\" string".into() });
                }
                match name.as_str() {
                    "true" => AstKind::Bool(true),
                    "false" => AstKind::Bool(false),
                    "inf" => AstKind::Float(f64::INFINITY),
                    "NaN" => AstKind::Float(f64::NAN),
                    _ => {
                        // `Name (` with blanks in between is still a call in RON.
                        let before = (self.at, self.line, self.col);
                        self.skip_blank()?;
                        if self.peek() == Some('(') {
                            self.bump();
                            AstKind::Call {
                                name,
                                args: self.args()?,
                            }
                        } else {
                            (self.at, self.line, self.col) = before;
                            AstKind::Ident(name)
                        }
                    }
                }
            }
            Some(c) => return Err(self.error(format!("expected a value, found `{c}`"))),
        };
        Ok(Ast { pos, kind })
    }

    /// Items separated by commas (a trailing comma allowed) up to `close`, which is consumed.
    fn sequence(
        &mut self,
        close: char,
        context: &str,
        mut item: impl FnMut(&mut Self) -> Result<(), SyntaxError>,
    ) -> Result<(), SyntaxError> {
        loop {
            self.skip_blank()?;
            if self.peek() == Some(close) {
                self.bump();
                return Ok(());
            }
            item(self)?;
            self.skip_blank()?;
            match self.peek() {
                Some(',') => {
                    self.bump();
                }
                Some(c) if c == close => {
                    self.bump();
                    return Ok(());
                }
                Some(c) => {
                    return Err(
                        self.error(format!("expected `,` or `{close}` {context}, found `{c}`"))
                    )
                }
                None => {
                    return Err(self.error(format!(
                        "expected `{close}` {context}, found the end of the file"
                    )))
                }
            }
        }
    }

    fn args(&mut self) -> Result<Vec<Arg>, SyntaxError> {
        let mut args = Vec::new();
        self.sequence(')', "to close the parentheses", |p| {
            p.skip_blank()?;
            let name_pos = p.pos();
            let start = (p.at, p.line, p.col);
            let mut name = None;
            if p.peek().is_some_and(|c| c.is_alphabetic() || c == '_') {
                let ident = p.ident();
                p.skip_blank()?;
                if p.peek() == Some(':') {
                    p.bump();
                    name = Some((ident, name_pos));
                } else {
                    (p.at, p.line, p.col) = start;
                }
            }
            let value = p.value()?;
            args.push(Arg { name, value });
            Ok(())
        })?;
        Ok(args)
    }

    fn ident(&mut self) -> String {
        let mut out = String::new();
        while let Some(c) = self.peek() {
            if c.is_alphanumeric() || c == '_' {
                out.push(c);
                self.bump();
            } else {
                break;
            }
        }
        out
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos();
        self.bump();
        let mut out = String::new();
        loop {
            match self.bump() {
                None => {
                    return Err(SyntaxError {
                        pos: start,
                        message: "unterminated string".into(),
                    })
                }
                Some('"') => return Ok(out),
                Some('\\') => {
                    let at = self.pos();
                    let escaped = match self.bump() {
                        Some('n') => '\n',
                        Some('t') => '\t',
                        Some('r') => '\r',
                        Some('0') => '\0',
                        Some('\\') => '\\',
                        Some('"') => '"',
                        Some('\'') => '\'',
                        Some('u') => self.unicode_escape(at)?,
                        _ => {
                            return Err(SyntaxError {
                                pos: at,
                                message: "unknown escape in string".into(),
                            })
                        }
                    };
                    out.push(escaped);
                }
                Some(c) => out.push(c),
            }
        }
    }

    fn unicode_escape(&mut self, at: Pos) -> Result<char, SyntaxError> {
        let bad = || SyntaxError {
            pos: at,
            message: "expected a unicode escape like \\u{1F600}".into(),
        };
        if self.bump() != Some('{') {
            return Err(bad());
        }
        let mut hex = String::new();
        loop {
            match self.bump() {
                Some('}') => break,
                Some(c) if c.is_ascii_hexdigit() && hex.len() < 6 => hex.push(c),
                _ => return Err(bad()),
            }
        }
        u32::from_str_radix(&hex, 16)
            .ok()
            .and_then(char::from_u32)
            .ok_or_else(bad)
    }

    fn number(&mut self) -> Result<AstKind, SyntaxError> {
        let pos = self.pos();
        let mut text = String::new();
        if let Some(sign @ ('-' | '+')) = self.peek() {
            text.push(sign);
            self.bump();
        }
        if self.peek() == Some('i') {
            let word = self.ident();
            return if word == "inf" {
                Ok(AstKind::Float(if text == "-" {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                }))
            } else {
                Err(SyntaxError {
                    pos,
                    message: format!("expected a number, found `{text}{word}`"),
                })
            };
        }
        let mut is_float = false;
        while let Some(c) = self.peek() {
            let exponent_sign = matches!(c, '-' | '+') && text.ends_with(['e', 'E']);
            if c.is_ascii_digit() || c == '_' || exponent_sign {
                text.push(c);
            } else if matches!(c, '.' | 'e' | 'E') {
                is_float = true;
                text.push(c);
            } else {
                break;
            }
            self.bump();
        }
        let digits: String = text.chars().filter(|&c| c != '_').collect();
        let bad = || SyntaxError {
            pos,
            message: format!("`{text}` is not a number"),
        };
        if is_float {
            digits.parse::<f64>().map(AstKind::Float).map_err(|_| bad())
        } else {
            digits.parse::<i64>().map(AstKind::Int).map_err(|_| bad())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(text: &str) -> (u32, u32) {
        let e = parse(text).unwrap_err();
        (e.pos.line, e.pos.col)
    }

    #[test]
    fn reads_calls_lists_maps_and_positions() {
        let ast =
            parse("(\n  main: \"a\",\n  trees: {\"a\": Seq([X, Y(k: -1.5e2, s: \"q\\\"\")])},\n)")
                .unwrap();
        let AstKind::Call { name, args } = &ast.kind else {
            panic!("{ast:?}")
        };
        assert!(name.is_empty());
        assert_eq!(args[0].name.as_ref().unwrap().0, "main");
        assert_eq!(
            args[1].value.pos,
            Pos {
                line: 3,
                col: 10,
                file: None
            }
        );
        let AstKind::Map(entries) = &args[1].value.kind else {
            panic!()
        };
        let AstKind::Call { name, args } = &entries[0].1.kind else {
            panic!()
        };
        assert_eq!(name, "Seq");
        let AstKind::List(items) = &args[0].value.kind else {
            panic!()
        };
        assert_eq!(items[0].kind, AstKind::Ident("X".into()));
        let AstKind::Call { args, .. } = &items[1].kind else {
            panic!()
        };
        assert_eq!(args[0].value.kind, AstKind::Float(-150.0));
        assert_eq!(args[1].value.kind, AstKind::Str("q\"".into()));
    }

    #[test]
    fn comments_and_trailing_commas_are_fine() {
        let ast = parse("// c\n[1, /* x /* nested */ */ 2,]").unwrap();
        assert_eq!(
            ast.kind,
            AstKind::List(vec![
                Ast {
                    pos: Pos {
                        line: 2,
                        col: 2,
                        file: None
                    },
                    kind: AstKind::Int(1)
                },
                Ast {
                    pos: Pos {
                        line: 2,
                        col: 26,
                        file: None
                    },
                    kind: AstKind::Int(2)
                },
            ])
        );
    }

    #[test]
    fn errors_point_at_the_offending_character() {
        assert_eq!(at("[1, 2"), (1, 6));
        assert_eq!(at("[1 2]"), (1, 4));
        assert_eq!(at("\n  \"abc"), (2, 3));
        assert_eq!(at("(a: 1) x"), (1, 8));
        assert_eq!(at("12abc"), (1, 3));
        assert_eq!(at("{1 2}"), (1, 4));
    }

    #[test]
    fn positions_name_their_file() {
        let ast = parse_file("[1,\n 2]", Path::new("dir/a.ron")).unwrap();
        let AstKind::List(items) = &ast.kind else {
            panic!("{ast:?}")
        };
        assert_eq!(items[1].pos.place(), "dir/a.ron:2:2");
        let e = parse_file("[1 2]", Path::new("dir/b.ron")).unwrap_err();
        assert_eq!(e.pos.place(), "dir/b.ron:1:4");
        assert!(std::ptr::eq(
            intern(Path::new("dir/a.ron")),
            intern(Path::new("dir/a.ron"))
        ));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let text = "[".repeat(100_000);
        assert!(parse(&text).unwrap_err().message.contains("nesting"));
    }

    #[test]
    fn arbitrary_bytes_never_panic() {
        // A cheap deterministic fuzz pass; the cargo-fuzz target goes further.
        let alphabet: Vec<char> = "()[]{}:,\"\\/*-+.eE019_aZ \n\tu#r".chars().collect();
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            let len = (state % 24) as usize;
            let mut s = String::new();
            for _ in 0..len {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s.push(alphabet[(state >> 33) as usize % alphabet.len()]);
            }
            let _ = parse(&s);
        }
    }
}
