//! Variable names under `variableNamingConvention="structured"` (FMI 2.0, section 2.2.9):
//!
//! ```text
//! name            = identifier | "der(" identifier ["," unsignedInteger] ")"
//! identifier      = B-name [arrayIndices] {"." B-name [arrayIndices]}
//! B-name          = nondigit {digit | nondigit} | Q-name
//! nondigit        = "_" | letters "a" to "z" | letters "A" to "Z"
//! Q-name          = "'" (Q-char | escape) {Q-char | escape} "'"
//! Q-char          = nondigit | digit | "!" | "#" | "$" | "%" | "&" | "(" | ")" | "*" | "+"
//!                 | "," | "-" | "." | "/" | ":" | ";" | "<" | ">" | "=" | "?" | "@" | "["
//!                 | "]" | "^" | "{" | "}" | "|" | "~" | " "
//! escape          = "\'" | "\"" | "\?" | "\\" | "\a" | "\b" | "\f" | "\n" | "\r" | "\t" | "\v"
//! arrayIndices    = "[" unsignedInteger {"," unsignedInteger} "]"
//! unsignedInteger = digit {digit}
//! ```

/// Whether `name` is a legal structured name.
pub(crate) fn is_structured_name(name: &str) -> bool {
    let mut p = Parser {
        s: name.as_bytes(),
        i: 0,
    };
    let ok = if let Some(rest) = name.strip_prefix("der(") {
        p.i = name.len() - rest.len();
        p.identifier() && (!p.eat(b',') || p.unsigned_integer()) && p.eat(b')')
    } else {
        p.identifier()
    };
    ok && p.i == p.s.len()
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn eat(&mut self, b: u8) -> bool {
        if self.peek() == Some(b) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn identifier(&mut self) -> bool {
        loop {
            if !self.b_name() {
                return false;
            }
            if self.peek() == Some(b'[') && !self.array_indices() {
                return false;
            }
            if !self.eat(b'.') {
                return true;
            }
        }
    }

    fn b_name(&mut self) -> bool {
        match self.peek() {
            Some(b'\'') => self.q_name(),
            Some(c) if is_nondigit(c) => {
                self.i += 1;
                while matches!(self.peek(), Some(c) if is_nondigit(c) || c.is_ascii_digit()) {
                    self.i += 1;
                }
                true
            }
            _ => false,
        }
    }

    fn q_name(&mut self) -> bool {
        self.i += 1; // opening quote
        let start = self.i;
        loop {
            match self.peek() {
                Some(b'\'') if self.i > start => {
                    self.i += 1;
                    return true;
                }
                Some(b'\\') => {
                    self.i += 1;
                    match self.peek() {
                        Some(
                            b'\'' | b'"' | b'?' | b'\\' | b'a' | b'b' | b'f' | b'n' | b'r' | b't'
                            | b'v',
                        ) => self.i += 1,
                        _ => return false,
                    }
                }
                Some(c) if is_q_char(c) => self.i += 1,
                _ => return false,
            }
        }
    }

    fn array_indices(&mut self) -> bool {
        self.i += 1; // '['
        loop {
            if !self.unsigned_integer() {
                return false;
            }
            if self.eat(b']') {
                return true;
            }
            if !self.eat(b',') {
                return false;
            }
        }
    }

    fn unsigned_integer(&mut self) -> bool {
        let start = self.i;
        while matches!(self.peek(), Some(c) if c.is_ascii_digit()) {
            self.i += 1;
        }
        self.i > start
    }
}

fn is_nondigit(c: u8) -> bool {
    c == b'_' || c.is_ascii_alphabetic()
}

fn is_q_char(c: u8) -> bool {
    is_nondigit(c) || c.is_ascii_digit() || b"!#$%&()*+,-./:;<>=?@[]^{}|~ ".contains(&c)
}

#[cfg(test)]
mod tests {
    use super::is_structured_name;

    #[test]
    fn legal_names() {
        for name in [
            "x",
            "_x1",
            "phi[1]",
            "a.b.c",
            "knee.phi[1,2].w",
            "der(x)",
            "der(joint.phi[2])",
            "der(x,2)",
            "'my name'",
            "'a\\'b'",
            "'a.b[1]'.c",
            "body.'q-1'[3]",
        ] {
            assert!(is_structured_name(name), "{name:?} should be legal");
        }
    }

    #[test]
    fn illegal_names() {
        for name in [
            "",
            "1x",
            "x.",
            ".x",
            "x..y",
            "phi[]",
            "phi[1",
            "phi[a]",
            "phi[1,]",
            "phi [1]",
            "der(x",
            "der()",
            "der(x,)",
            "der(x)y",
            "a b",
            "x-y",
            "''",
            "'abc",
            "'a\\qb'",
            "phi[1][2]",
            "é",
        ] {
            assert!(!is_structured_name(name), "{name:?} should be illegal");
        }
    }
}
