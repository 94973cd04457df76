//! Text from files made safe to show: file names, joint and animation names and messages that
//! reach a terminal or a log have their control and invisible characters escaped, so that a
//! name holding an escape sequence or a line break cannot rewrite the screen or forge a line.

use std::borrow::Cow;
use std::fmt;
use std::path::Path;

/// Characters that print as nothing or move the cursor: controls (line breaks and tabs
/// included), byte-order marks, zero-width and direction marks.
pub fn is_hidden(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{feff}' | '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{206f}')
}

/// Appends `c` as Rust writes it escaped (`\0`, `\n`, `\u{1b}`, `\u{feff}`).
pub fn push_escaped(out: &mut String, c: char) {
    let before = out.len();
    out.extend(c.escape_debug());
    if out[before..].chars().eq(std::iter::once(c)) {
        // escape_debug leaves some format characters as they are.
        out.truncate(before);
        out.extend(c.escape_unicode());
    }
}

/// `s` with every hidden character escaped; borrowed when there is none.
pub fn escaped(s: &str) -> Cow<'_, str> {
    if !s.chars().any(is_hidden) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if is_hidden(c) {
            push_escaped(&mut out, c);
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// `s` escaped as [`escaped`] does, but keeping line breaks: for a message of several lines
/// whose parts are already escaped where they came from a file.
pub fn escaped_keeping_lines(s: &str) -> Cow<'_, str> {
    if !s.chars().any(|c| c != '\n' && is_hidden(c)) {
        return Cow::Borrowed(s);
    }
    Cow::Owned(s.split('\n').map(|line| escaped(line).into_owned()).collect::<Vec<_>>().join("\n"))
}

/// A path for a message: shown as [`Path::display`] shows it, hidden characters escaped.
#[derive(Clone, Copy)]
pub struct Shown<'a>(pub &'a Path);

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&escaped(&self.0.to_string_lossy()))
    }
}

impl fmt::Debug for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// [`Shown`] for a path.
pub fn shown<P: AsRef<Path> + ?Sized>(path: &P) -> Shown<'_> {
    Shown(path.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_characters_are_escaped_and_plain_text_is_borrowed() {
        assert!(matches!(escaped("walk 01.bvh"), Cow::Borrowed(_)));
        assert_eq!(escaped("a\u{1b}[2Jb"), "a\\u{1b}[2Jb");
        assert_eq!(escaped("x\ny\0"), "x\\ny\\0");
        assert_eq!(escaped("\u{feff}k"), "\\u{feff}k");
        assert_eq!(escaped("\u{200b}"), "\\u{200b}");
        assert_eq!(escaped_keeping_lines("one\u{1b}\ntwo"), "one\\u{1b}\ntwo");
        assert_eq!(shown(Path::new("dir/a\rb.bvh")).to_string(), "dir/a\\rb.bvh");
    }
}
