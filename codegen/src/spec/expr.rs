//! Lexer and Pratt parser of the expression language.
//!
//! Precedence, lowest first:
//!
//! | operators            | associativity   |
//! |----------------------|-----------------|
//! | `< > <= >=`          | none            |
//! | `+ -`                | left            |
//! | `* /`                | left            |
//! | unary `-` `+`        | prefix          |
//! | `^` `**`             | right           |
//! | calls, `B.f`, `( )`  |                 |
//!
//! so `-x^2 = -(x^2)`, `2^3^2 = 2^(3^2)`, `2^-1` is allowed and `-a*b` is
//! `(-a)*b`.

use super::ast::{
    function_info, is_velocity_field, BinOp, Expr, ExprKind, FunctionInfo, Loc, FIELDS, FUNCTIONS,
};
use super::error::{excerpt, hint};

/// A parse error at a location.
#[derive(Debug)]
pub(crate) struct ExprError {
    pub loc: Loc,
    pub message: String,
    /// How to fix it, when there is more to say than the message does.
    pub help: Option<String>,
}

impl ExprError {
    fn new(loc: Loc, message: impl Into<String>) -> Self {
        ExprError {
            loc,
            message: message.into(),
            help: None,
        }
    }

    fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

/// Deepest nesting of parentheses, unary operators and right-associative
/// powers the parser recurses into.
const MAX_NESTING: usize = 100;
/// Tallest tree accepted. A chain of sums or of products is not nesting: a
/// chain of more than [`BALANCE_FROM`] operands is stored as a balanced tree,
/// so `x1 + x2 + ... + x50000` is about 17 levels tall.
const MAX_HEIGHT: usize = 256;
/// Chains of up to this many operands keep the left-associative tree of the
/// text (`a - b - c` is `(a - b) - c`); longer ones are balanced
/// (`(x1 - x2) - (x3 + x4)` for `x1 - x2 - x3 - x4`): the same value, and the
/// CAS flattens sums and products into one node either way.
const BALANCE_FROM: usize = 32;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Pow,
    LParen,
    RParen,
    Comma,
    Dot,
    Lt,
    Gt,
    Le,
    Ge,
    Eof,
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    start: usize,
    text: String,
}

fn describe(t: &Token) -> String {
    match &t.tok {
        Tok::Num(_) => format!("number `{}`", excerpt(&t.text)),
        Tok::Ident(s) => format!("name `{}`", excerpt(s)),
        Tok::Eof => "end of expression".to_string(),
        _ => format!("`{}`", t.text),
    }
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

struct Lexer<'a, 'l> {
    text: &'a str,
    loc_of: &'l dyn Fn(usize) -> Loc,
}

impl Lexer<'_, '_> {
    fn err(&self, offset: usize, message: impl Into<String>) -> ExprError {
        ExprError::new((self.loc_of)(offset), message)
    }

    fn char_at(&self, i: usize) -> Option<char> {
        self.text.get(i..).and_then(|s| s.chars().next())
    }

    fn tokens(&self) -> Result<Vec<Token>, ExprError> {
        let text = self.text;
        let bytes = text.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while let Some(c) = self.char_at(i) {
            let start = i;
            if c.is_whitespace() {
                i += c.len_utf8();
                continue;
            }
            let next = self.char_at(i + c.len_utf8());
            let digit_next = next.is_some_and(|n| n.is_ascii_digit());
            if c.is_ascii_digit() || (c == '.' && digit_next) {
                i = self.number(start)?;
                let lexeme = &text[start..i];
                let value: f64 = lexeme.parse().map_err(|_| {
                    self.err(start, format!("malformed number `{}`", excerpt(lexeme)))
                })?;
                if !value.is_finite() {
                    return Err(self.err(
                        start,
                        format!(
                            "number `{}` is too large: expected a finite number",
                            excerpt(lexeme)
                        ),
                    ));
                }
                out.push(Token {
                    tok: Tok::Num(value),
                    start,
                    text: lexeme.to_string(),
                });
                continue;
            }
            if is_ident_start(c) {
                while i < bytes.len() && is_ident_char(bytes[i] as char) {
                    i += 1;
                }
                let s = &text[start..i];
                out.push(Token {
                    tok: Tok::Ident(s.to_string()),
                    start,
                    text: s.to_string(),
                });
                continue;
            }
            let two = text.get(i..i + 2).unwrap_or("");
            let (tok, len) = match (c, two) {
                (_, "**") => (Tok::Pow, 2),
                (_, "<=") => (Tok::Le, 2),
                (_, ">=") => (Tok::Ge, 2),
                (_, "==") | (_, "!=") => {
                    return Err(self.err(
                        start,
                        format!(
                            "`{two}` is not supported: expected one of the comparisons \
                             `<`, `>`, `<=`, `>=` (only as the condition of `if`)"
                        ),
                    ))
                }
                (_, "&&") | (_, "||") => {
                    return Err(self.err(
                        start,
                        format!("logical operator `{two}` is not supported: nest `if` instead"),
                    ))
                }
                ('+', _) => (Tok::Plus, 1),
                ('-', _) => (Tok::Minus, 1),
                ('*', _) => (Tok::Star, 1),
                ('/', _) => (Tok::Slash, 1),
                ('^', _) => (Tok::Pow, 1),
                ('(', _) => (Tok::LParen, 1),
                (')', _) => (Tok::RParen, 1),
                (',', _) => (Tok::Comma, 1),
                ('.', _) => (Tok::Dot, 1),
                ('<', _) => (Tok::Lt, 1),
                ('>', _) => (Tok::Gt, 1),
                _ => {
                    let extra = if c.is_alphabetic() {
                        " (names are ASCII: letters, digits and `_`, not starting with a digit)"
                    } else if c == '[' || c == '{' {
                        " (only `(` `)` group expressions)"
                    } else {
                        ""
                    };
                    return Err(self.err(
                        start,
                        format!(
                            "unexpected character `{}` in expression: expected a number, a name, \
                             an operator (+ - * / ^ **), a comparison, `(`, `)` or `,`{extra}",
                            c.escape_debug()
                        ),
                    ));
                }
            };
            i += len;
            out.push(Token {
                tok,
                start,
                text: text[start..i].to_string(),
            });
        }
        out.push(Token {
            tok: Tok::Eof,
            start: text.len(),
            text: String::new(),
        });
        Ok(out)
    }

    /// Scans a number starting at `start`; returns the end offset.
    fn number(&self, start: usize) -> Result<usize, ExprError> {
        let b = self.text.as_bytes();
        let digit = |i: usize| i < b.len() && b[i].is_ascii_digit();
        let mut i = start;
        while digit(i) {
            i += 1;
        }
        if i < b.len() && b[i] == b'.' {
            i += 1;
            while digit(i) {
                i += 1;
            }
        }
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                j += 1;
            }
            if !digit(j) {
                return Err(self.err(
                    i,
                    format!(
                        "malformed number `{}`: expected digits after the exponent `{}`",
                        excerpt(&self.text[start..j]),
                        b[i] as char
                    ),
                ));
            }
            i = j;
            while digit(i) {
                i += 1;
            }
        }
        if let Some(c) = self.char_at(i) {
            if is_ident_char(c) || c == '.' {
                let what = if is_ident_start(c) {
                    format!(
                        "expected an operator after number `{}`, found `{c}` \
                         (implicit multiplication is not supported: write `{}*{c}`)",
                        &self.text[start..i],
                        &self.text[start..i]
                    )
                } else {
                    format!(
                        "malformed number `{}{}`",
                        excerpt(&self.text[start..i]),
                        c.escape_debug()
                    )
                };
                return Err(self.err(i, what));
            }
        }
        Ok(i)
    }
}

struct Parser<'l> {
    toks: Vec<Token>,
    pos: usize,
    nesting: usize,
    loc_of: &'l dyn Fn(usize) -> Loc,
}

type Parsed = (Expr, usize);

impl Parser<'_> {
    fn peek(&self) -> &Token {
        &self.toks[self.pos.min(self.toks.len() - 1)]
    }

    fn bump(&mut self) -> Token {
        let t = self.peek().clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        t
    }

    fn loc(&self, t: &Token) -> Loc {
        (self.loc_of)(t.start)
    }

    fn err(&self, t: &Token, message: impl Into<String>) -> ExprError {
        ExprError::new(self.loc(t), message)
    }

    fn check_height(&self, h: usize, t: &Token) -> Result<(), ExprError> {
        if h > MAX_HEIGHT {
            Err(self
                .err(
                    t,
                    format!("expression is too deeply nested (more than {MAX_HEIGHT} levels)"),
                )
                .help("split it into `[definitions]` that refer to each other"))
        } else {
            Ok(())
        }
    }

    fn expr(&mut self, min_bp: u8) -> Result<Parsed, ExprError> {
        self.nesting += 1;
        if self.nesting > MAX_NESTING {
            let t = self.peek().clone();
            return Err(self
                .err(
                    &t,
                    format!("expression is too deeply nested (more than {MAX_NESTING} levels)"),
                )
                .help("split it into `[definitions]` that refer to each other"));
        }
        let r = self.expr_inner(min_bp);
        self.nesting -= 1;
        r
    }

    fn expr_inner(&mut self, min_bp: u8) -> Result<Parsed, ExprError> {
        let (mut lhs, mut height) = self.prefix()?;
        let mut lhs_is_cmp = false;
        // The operands of a chain of `+ -` or of `* /` at this level, applied
        // to `lhs` when the chain ends.
        let mut chain: Vec<Link> = Vec::new();
        loop {
            let t = self.peek().clone();
            let (op, lbp, rbp) = match t.tok {
                Tok::Lt => (BinOp::Lt, 1, 2),
                Tok::Gt => (BinOp::Gt, 1, 2),
                Tok::Le => (BinOp::Le, 1, 2),
                Tok::Ge => (BinOp::Ge, 1, 2),
                Tok::Plus => (BinOp::Add, 3, 4),
                Tok::Minus => (BinOp::Sub, 3, 4),
                Tok::Star => (BinOp::Mul, 5, 6),
                Tok::Slash => (BinOp::Div, 5, 6),
                Tok::Pow => (BinOp::Pow, 9, 8),
                Tok::RParen | Tok::Comma | Tok::Eof => break,
                Tok::Dot | Tok::Num(_) | Tok::Ident(_) | Tok::LParen => {
                    return Err(self.no_operator(&t))
                }
            };
            if lbp < min_bp {
                break;
            }
            let class = op_class(op);
            if chain.first().is_some_and(|l| op_class(l.op) != class) {
                (lhs, height) = self.close_chain(lhs, height, &mut chain, &t)?;
            }
            if op.is_comparison() && (lhs_is_cmp || lhs.is_comparison()) {
                return Err(self.chained_comparison(&t));
            }
            self.bump();
            let (rhs, rh) = self.expr(rbp)?;
            if class == Class::Other {
                height = 1 + height.max(rh);
                self.check_height(height, &t)?;
                lhs = Expr::new(
                    ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                    self.loc(&t),
                );
                lhs_is_cmp = op.is_comparison();
            } else {
                chain.push(Link {
                    op,
                    loc: self.loc(&t),
                    expr: rhs,
                    height: rh,
                });
                lhs_is_cmp = false;
            }
        }
        let end = self.peek().clone();
        let (lhs, height) = self.close_chain(lhs, height, &mut chain, &end)?;
        Ok((lhs, height))
    }

    #[cold]
    #[inline(never)]
    fn no_operator(&self, t: &Token) -> ExprError {
        if t.tok == Tok::Dot {
            return self.err(
                t,
                "unexpected `.`: expected an operator (field access is written `body.field`)",
            );
        }
        self.err(
            t,
            format!(
                "expected an operator, `,`, `)` or end of expression, found {} \
                 (implicit multiplication is not supported: write `*`)",
                describe(t)
            ),
        )
        .help("write `*` between two factors")
    }

    #[cold]
    #[inline(never)]
    fn chained_comparison(&self, t: &Token) -> ExprError {
        self.err(
            t,
            "comparisons cannot be chained: expected a single comparison such as `a < b` \
             as the condition of `if`",
        )
        .help("nest `if` for two conditions: `if(a < b, if(b < c, x, y), y)`")
    }

    /// Applies a chain of `+ -` or `* /` operands to `lhs`: left-associative
    /// up to [`BALANCE_FROM`] operands, balanced beyond.
    fn close_chain(
        &self,
        lhs: Expr,
        height: usize,
        chain: &mut Vec<Link>,
        at: &Token,
    ) -> Result<Parsed, ExprError> {
        if chain.is_empty() {
            return Ok((lhs, height));
        }
        let links = std::mem::take(chain);
        let (e, h) = if links.len() < BALANCE_FROM {
            let mut acc = (lhs, height);
            for l in links {
                let h = 1 + acc.1.max(l.height);
                acc = (
                    Expr::new(
                        ExprKind::Binary(l.op, Box::new(acc.0), Box::new(l.expr)),
                        l.loc,
                    ),
                    h,
                );
            }
            acc
        } else {
            let class = op_class(links[0].op);
            let mut terms: Vec<Term> = Vec::with_capacity(links.len() + 1);
            terms.push(Term {
                inverse: false,
                loc: lhs.loc,
                expr: lhs,
                height,
            });
            terms.extend(links.into_iter().map(|l| Term {
                inverse: matches!(l.op, BinOp::Sub | BinOp::Div),
                loc: l.loc,
                expr: l.expr,
                height: l.height,
            }));
            balanced(terms, class)
        };
        self.check_height(h, at)?;
        Ok((e, h))
    }

    fn prefix(&mut self) -> Result<Parsed, ExprError> {
        let t = self.bump();
        match &t.tok {
            Tok::Num(v) => Ok((Expr::num(*v, self.loc(&t)), 1)),
            Tok::Ident(name) => {
                let name = name.clone();
                match self.peek().tok {
                    Tok::LParen => self.call(name, &t),
                    Tok::Dot => self.field(name, &t),
                    _ => {
                        if function_info(&name).is_some() {
                            return Err(self.no_arguments(&name, &t));
                        }
                        Ok((Expr::ident(name, self.loc(&t)), 1))
                    }
                }
            }
            Tok::LParen => {
                let inner = self.expr(0)?;
                let close = self.peek().clone();
                if close.tok != Tok::RParen {
                    return Err(self.unclosed_paren(&t, &close));
                }
                self.bump();
                Ok(inner)
            }
            Tok::Minus => {
                let (e, h) = self.expr(7)?;
                self.check_height(h + 1, &t)?;
                Ok((Expr::new(ExprKind::Neg(Box::new(e)), self.loc(&t)), h + 1))
            }
            Tok::Plus => self.expr(7),
            Tok::Eof if t.start == 0 || self.toks.len() == 1 => {
                Err(self.err(&t, "empty expression: expected an expression"))
            }
            _ => Err(self.no_operand(&t)),
        }
    }

    #[cold]
    #[inline(never)]
    fn no_arguments(&self, name: &str, t: &Token) -> ExprError {
        self.err(
            t,
            format!("function `{name}` used without arguments: write `{name}(...)`"),
        )
    }

    #[cold]
    #[inline(never)]
    fn unclosed_paren(&self, open: &Token, close: &Token) -> ExprError {
        self.err(
            close,
            format!(
                "expected `)` to close the `(` at column {}, found {}",
                self.loc(open).col,
                describe(close)
            ),
        )
        .help("every `(` needs a matching `)`")
    }

    #[cold]
    #[inline(never)]
    fn no_operand(&self, t: &Token) -> ExprError {
        self.err(
            t,
            format!(
                "expected an expression (a number, a name, a call or `(`), found {}",
                describe(t)
            ),
        )
    }

    fn field(&mut self, base: String, base_tok: &Token) -> Result<Parsed, ExprError> {
        self.bump(); // the dot
        let f = self.bump();
        let Tok::Ident(field) = &f.tok else {
            return Err(self.err(
                &f,
                format!(
                    "expected a field name after `{base}.`, found {} (fields: {})",
                    describe(&f),
                    FIELDS.join(", ")
                ),
            ));
        };
        if !FIELDS.contains(&field.as_str()) {
            return Err(self.err(
                &f,
                format!(
                    "unknown field `{}` of `{base}`{}",
                    excerpt(field),
                    hint(field, "fields", FIELDS)
                ),
            ));
        }
        if self.peek().tok == Tok::Dot {
            let d = self.peek().clone();
            return Err(self.err(
                &d,
                "unexpected `.`: fields have no fields of their own (expected an operator)",
            ));
        }
        Ok((
            Expr::new(ExprKind::Field(base, field.clone()), self.loc(base_tok)),
            1,
        ))
    }

    /// Parses the arguments of a call. The checks of the call are in
    /// [`Parser::finish_call`], out of this recursive frame: the parser
    /// recurses once per level of nesting, and small frames keep deep (but
    /// allowed) nesting well inside a thread's stack.
    fn call(&mut self, name: String, name_tok: &Token) -> Result<Parsed, ExprError> {
        let Some(info) = function_info(&name) else {
            return Err(self.unknown_function(&name, name_tok));
        };
        let open = self.bump();
        let mut args = Vec::new();
        let mut height = 0;
        if self.peek().tok == Tok::RParen {
            self.bump();
        } else {
            loop {
                let (a, h) = self.expr(0)?;
                height = height.max(h);
                args.push(a);
                let t = self.bump();
                match t.tok {
                    Tok::Comma => continue,
                    Tok::RParen => break,
                    _ => return Err(self.bad_argument_separator(&name, &open, &t)),
                }
            }
        }
        self.finish_call(name, info, args, height, name_tok)
    }

    #[cold]
    #[inline(never)]
    fn unknown_function(&self, name: &str, name_tok: &Token) -> ExprError {
        let names: Vec<&str> = FUNCTIONS.iter().map(|f| f.name).collect();
        self.err(
            name_tok,
            format!(
                "unknown function `{}`{}",
                excerpt(name),
                hint(name, "functions", &names)
            ),
        )
    }

    #[cold]
    #[inline(never)]
    fn bad_argument_separator(&self, name: &str, open: &Token, t: &Token) -> ExprError {
        self.err(
            t,
            format!(
                "expected `,` or `)` in the arguments of `{name}` (opened at column {}), found {}",
                self.loc(open).col,
                describe(t)
            ),
        )
    }

    /// Arity, `if` and `dot` checks of a parsed call, and its node.
    #[inline(never)]
    fn finish_call(
        &self,
        name: String,
        info: &FunctionInfo,
        mut args: Vec<Expr>,
        height: usize,
        name_tok: &Token,
    ) -> Result<Parsed, ExprError> {
        let n = args.len();
        let ok = n >= info.min_args && info.max_args.is_none_or(|m| n <= m);
        if !ok {
            let expected = match info.max_args {
                Some(m) if m == info.min_args => format!("{m}"),
                Some(m) => format!("{} to {m}", info.min_args),
                None => format!("at least {}", info.min_args),
            };
            let plural = if expected == "1" { "" } else { "s" };
            return Err(self.err(
                name_tok,
                format!("`{name}` takes {expected} argument{plural}, found {n}"),
            ));
        }
        let loc = self.loc(name_tok);
        let height = height + 1;
        self.check_height(height, name_tok)?;
        match name.as_str() {
            "if" if !args[0].is_comparison() => {
                return Err(ExprError::new(
                    args[0].loc,
                    format!(
                        "the condition of `if` must be a comparison (`a < b`, `a > b`, \
                         `a <= b` or `a >= b`), found `{}`",
                        excerpt(&args[0].to_string())
                    ),
                ));
            }
            "dot" => {
                let mut bad: Option<(Loc, &str)> = None;
                args[0].walk(&mut |e| {
                    if bad.is_some() {
                        return;
                    }
                    match &e.kind {
                        ExprKind::Call(n, _) if n == "dot" => {
                            bad = Some((
                                e.loc,
                                "nested `dot()`: second time derivatives are not available",
                            ))
                        }
                        // Positions and attitudes differentiate; velocity
                        // fields would need accelerations.
                        ExprKind::Field(_, f) if is_velocity_field(f) => {
                            bad = Some((
                                e.loc,
                                "`dot()` of a velocity field (`vx` ... `wz`, `wx_body` ...) is not available: \
                                 it would need accelerations; `dot()` takes positions and \
                                 attitudes (`x` `y` `z` `pitch` `yaw` `roll`)",
                            ))
                        }
                        _ => {}
                    }
                });
                if let Some((loc, msg)) = bad {
                    return Err(ExprError::new(loc, msg));
                }
            }
            _ => {}
        }
        let kind = match name.as_str() {
            "pow" if args.len() == 2 => {
                let b = args.pop().expect("two arguments");
                let a = args.pop().expect("two arguments");
                ExprKind::Binary(BinOp::Pow, Box::new(a), Box::new(b))
            }
            "log" => ExprKind::Call("ln".to_string(), args),
            _ => ExprKind::Call(name, args),
        };
        Ok((Expr::new(kind, loc), height))
    }
}

/// One `op operand` of a chain.
struct Link {
    op: BinOp,
    loc: Loc,
    expr: Expr,
    height: usize,
}

/// An operand of a chain with its sign (`-`) or inversion (`/`).
struct Term {
    inverse: bool,
    loc: Loc,
    expr: Expr,
    height: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Sum,
    Product,
    Other,
}

fn op_class(op: BinOp) -> Class {
    match op {
        BinOp::Add | BinOp::Sub => Class::Sum,
        BinOp::Mul | BinOp::Div => Class::Product,
        _ => Class::Other,
    }
}

/// A balanced tree for `t0 op1 t1 op2 t2 ...` (the first term is not
/// inverted); the height of the tree is about log2 of the number of terms.
fn balanced(mut terms: Vec<Term>, class: Class) -> Parsed {
    if terms.len() == 1 {
        let t = terms.pop().expect("one term");
        return (t.expr, t.height);
    }
    let mid = terms.len() / 2;
    let mut right = terms.split_off(mid);
    // t0 ... + (s_mid t_mid + ...): with s_mid negative, the right half is
    // subtracted with its signs flipped.
    let inverse = right[0].inverse;
    let loc = right[0].loc;
    if inverse {
        for t in &mut right {
            t.inverse = !t.inverse;
        }
    }
    let (l, lh) = balanced(terms, class);
    let (r, rh) = balanced(right, class);
    let op = match (class, inverse) {
        (Class::Product, false) => BinOp::Mul,
        (Class::Product, true) => BinOp::Div,
        (_, false) => BinOp::Add,
        (_, true) => BinOp::Sub,
    };
    (
        Expr::new(ExprKind::Binary(op, Box::new(l), Box::new(r)), loc),
        1 + lh.max(rh),
    )
}

/// Reports the first comparison that is not the condition of an `if`.
fn check_comparisons(e: &Expr, allowed: bool) -> Result<(), ExprError> {
    match &e.kind {
        ExprKind::Binary(op, a, b) => {
            if op.is_comparison() && !allowed {
                return Err(ExprError::new(
                    e.loc,
                    format!(
                        "comparison `{}` is only allowed as the condition of \
                         `if(condition, then, else)`",
                        op.symbol()
                    ),
                ));
            }
            check_comparisons(a, false)?;
            check_comparisons(b, false)
        }
        ExprKind::Neg(a) => check_comparisons(a, false),
        ExprKind::Call(name, args) => {
            for (i, a) in args.iter().enumerate() {
                check_comparisons(a, name == "if" && i == 0)?;
            }
            Ok(())
        }
        ExprKind::Num(_) | ExprKind::Ident(_) | ExprKind::Field(..) => Ok(()),
    }
}

/// Parses `text`; `loc_of` maps a byte offset in `text` to a location.
pub(crate) fn parse(text: &str, loc_of: &dyn Fn(usize) -> Loc) -> Result<Expr, ExprError> {
    let toks = Lexer { text, loc_of }.tokens()?;
    let mut p = Parser {
        toks,
        pos: 0,
        nesting: 0,
        loc_of,
    };
    let (e, _) = p.expr(0)?;
    let t = p.peek().clone();
    match t.tok {
        Tok::Eof => {}
        Tok::RParen => {
            return Err(p.err(
                &t,
                "unmatched `)`: expected an operator or end of expression",
            ))
        }
        _ => {
            return Err(p.err(
                &t,
                format!(
                    "expected an operator or end of expression, found {}",
                    describe(&t)
                ),
            ))
        }
    }
    check_comparisons(&e, false)?;
    Ok(e)
}
