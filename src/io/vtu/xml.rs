//! A minimal non-validating XML scanner for the subset that VTK writes: elements,
//! attributes, character data, CDATA, comments, processing instructions and a DOCTYPE.
//! Entities are decoded in attribute values only (numeric text never contains them).

use std::borrow::Cow;

/// Deepest element nesting the scanner accepts; VTK files nest about 6 levels.
const MAX_DEPTH: usize = 64;

/// An element with its attributes, child elements and own character data.
#[derive(Debug, Default)]
pub struct Element<'a> {
    pub name: &'a str,
    pub attrs: Vec<(&'a str, Cow<'a, str>)>,
    pub children: Vec<Element<'a>>,
    /// The element's own text segments (not those of its children), borrowed from the file.
    pub text: Vec<&'a str>,
    /// Byte offset of the `<` of the start tag.
    pub pos: usize,
}

impl<'a> Element<'a> {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| *k == name).map(|(_, v)| v.as_ref())
    }

    pub fn child(&self, name: &str) -> Option<&Element<'a>> {
        self.children.iter().find(|c| c.name == name)
    }

    pub fn children_named<'s>(&'s self, name: &'s str) -> impl Iterator<Item = &'s Element<'a>> + 's {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// A syntax error at byte offset `pos`.
#[derive(Debug)]
pub struct Error {
    pub pos: usize,
    pub message: String,
}

fn err<T>(pos: usize, message: impl Into<String>) -> Result<T, Error> {
    Err(Error { pos, message: message.into() })
}

/// Parses a whole document and returns its root element.
pub fn parse(src: &str) -> Result<Element<'_>, Error> {
    let mut p = Parser { src, pos: 0 };
    if src.starts_with('\u{feff}') {
        p.pos = 3;
    }
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    while p.pos < src.len() {
        let rest = &src[p.pos..];
        if let Some(after) = rest.strip_prefix("<!--") {
            p.pos = p.skip_past(after, "-->", "unterminated comment")?;
        } else if let Some(after) = rest.strip_prefix("<?") {
            p.pos = p.skip_past(after, "?>", "unterminated processing instruction")?;
        } else if let Some(after) = rest.strip_prefix("<![CDATA[") {
            let start = p.pos + 9;
            let end = after
                .find("]]>")
                .map(|i| start + i)
                .ok_or_else(|| Error { pos: p.pos, message: "unterminated CDATA section".into() })?;
            match stack.last_mut() {
                Some(el) => el.text.push(&src[start..end]),
                None => return err(p.pos, "CDATA outside the root element"),
            }
            p.pos = end + 3;
        } else if rest.starts_with("<!") {
            p.skip_doctype()?;
        } else if rest.starts_with("</") {
            let start = p.pos;
            p.pos += 2;
            let name = p.name()?;
            p.skip_ws();
            if !src[p.pos..].starts_with('>') {
                return err(p.pos, format!("expected '>' to close </{name}"));
            }
            p.pos += 1;
            let el = match stack.pop() {
                Some(el) => el,
                None => return err(start, format!("closing tag </{name}> without an open element")),
            };
            if el.name != name {
                return err(start, format!("closing tag </{name}> does not match <{}>", el.name));
            }
            match stack.last_mut() {
                Some(parent) => parent.children.push(el),
                None => root = Some(el),
            }
        } else if rest.starts_with('<') {
            let start = p.pos;
            if root.is_some() {
                return err(start, "content after the root element");
            }
            p.pos += 1;
            let (el, self_closing) = p.start_tag(start)?;
            if self_closing {
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            } else {
                if stack.len() >= MAX_DEPTH {
                    return err(start, "elements nested too deeply");
                }
                stack.push(el);
            }
        } else {
            let end = rest.find('<').map_or(src.len(), |i| p.pos + i);
            let text = &src[p.pos..end];
            match stack.last_mut() {
                Some(el) => el.text.push(text),
                None if text.trim().is_empty() => {}
                None => return err(p.pos, "text outside the root element (is this an XML file?)"),
            }
            p.pos = end;
        }
    }
    if let Some(open) = stack.last() {
        return err(src.len(), format!("unexpected end of file inside <{}> (truncated file?)", open.name));
    }
    root.ok_or(Error { pos: src.len(), message: "no root element (empty file?)".into() })
}

struct Parser<'a> {
    src: &'a str,
    pos: usize,
}

impl<'a> Parser<'a> {
    /// Position just past `end` in `after` (a suffix of the source), or an error.
    fn skip_past(&self, after: &str, end: &str, message: &str) -> Result<usize, Error> {
        match after.find(end) {
            Some(i) => Ok(self.src.len() - after.len() + i + end.len()),
            None => err(self.pos, message),
        }
    }

    /// Skips `<!DOCTYPE …>` including an internal subset in brackets.
    fn skip_doctype(&mut self) -> Result<(), Error> {
        let start = self.pos;
        let mut depth = 0i32;
        for (i, c) in self.src[self.pos..].char_indices() {
            match c {
                '[' => depth += 1,
                ']' => depth -= 1,
                '>' if depth <= 0 => {
                    self.pos += i + 1;
                    return Ok(());
                }
                _ => {}
            }
        }
        err(start, "unterminated <! declaration")
    }

    fn skip_ws(&mut self) {
        let rest = &self.src[self.pos..];
        self.pos += rest.len() - rest.trim_start_matches([' ', '\t', '\r', '\n']).len();
    }

    fn name(&mut self) -> Result<&'a str, Error> {
        let rest = &self.src[self.pos..];
        let len = rest
            .find(|c: char| c.is_ascii_whitespace() || matches!(c, '/' | '>' | '=' | '<' | '"' | '\''))
            .unwrap_or(rest.len());
        if len == 0 {
            return err(self.pos, "expected a name");
        }
        self.pos += len;
        Ok(&rest[..len])
    }

    /// Parses a start tag after its `<`; returns the element and whether it ended in `/>`.
    fn start_tag(&mut self, start: usize) -> Result<(Element<'a>, bool), Error> {
        let name = self.name()?;
        let mut el = Element { name, pos: start, ..Element::default() };
        loop {
            let before = self.pos;
            self.skip_ws();
            let rest = &self.src[self.pos..];
            if rest.starts_with("/>") {
                self.pos += 2;
                return Ok((el, true));
            }
            if rest.starts_with('>') {
                self.pos += 1;
                return Ok((el, false));
            }
            if rest.is_empty() {
                return err(start, format!("unexpected end of file in the <{name}> tag"));
            }
            if self.pos == before {
                return err(self.pos, format!("expected white space between attributes of <{name}>"));
            }
            let key = self.name()?;
            self.skip_ws();
            if !self.src[self.pos..].starts_with('=') {
                return err(self.pos, format!("expected '=' after attribute {key} of <{name}>"));
            }
            self.pos += 1;
            self.skip_ws();
            let quote = match self.src[self.pos..].chars().next() {
                Some(q @ ('"' | '\'')) => q,
                _ => return err(self.pos, format!("expected a quoted value for attribute {key}")),
            };
            let vstart = self.pos + 1;
            let vlen = self.src[vstart..]
                .find(quote)
                .ok_or_else(|| Error { pos: self.pos, message: format!("unterminated value of attribute {key}") })?;
            let raw = &self.src[vstart..vstart + vlen];
            if raw.contains('<') {
                return err(vstart, format!("'<' in the value of attribute {key}"));
            }
            self.pos = vstart + vlen + 1;
            if el.attrs.iter().any(|(k, _)| *k == key) {
                return err(before, format!("attribute {key} appears twice in <{name}>"));
            }
            let value = decode_entities(raw)
                .ok_or_else(|| Error { pos: vstart, message: format!("bad entity reference in attribute {key}") })?;
            el.attrs.push((key, value));
        }
    }
}

/// Decodes the predefined and numeric character references.
fn decode_entities(raw: &str) -> Option<Cow<'_, str>> {
    if !raw.contains('&') {
        return Some(Cow::Borrowed(raw));
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let semi = rest[i..].find(';')? + i;
        let entity = &rest[i + 1..semi];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x").or_else(|| entity.strip_prefix("#X")) {
                    u32::from_str_radix(hex, 16).ok()?
                } else {
                    entity.strip_prefix('#')?.parse().ok()?
                };
                char::from_u32(code)?
            }
        };
        out.push(c);
        rest = &rest[semi + 1..];
    }
    out.push_str(rest);
    Some(Cow::Owned(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanner_handles_comments_cdata_and_entities() {
        let src = "\u{feff}<?xml version='1.0'?>\n<!DOCTYPE x [<!ENTITY a 'b'>]>\n<!-- c -->\
                   <a  k = 'x&amp;&#65;&#x42;' ><b/><![CDATA[1 2]]> 3 </a  >\n";
        let root = parse(src).unwrap();
        assert_eq!(root.name, "a");
        assert_eq!(root.attr("k"), Some("x&AB"));
        assert_eq!(root.children.len(), 1);
        assert_eq!(root.text.concat().split_whitespace().count(), 3);
    }

    #[test]
    fn scanner_rejects_bad_nesting_and_truncation() {
        for bad in ["<a><b></a></b>", "<a><b>", "<a", "<a k=1/>", "x", "", "<a></a><b/>", "<a k='1' k='2'/>"] {
            assert!(parse(bad).is_err(), "{bad:?} was accepted");
        }
        let deep = "<a>".repeat(1000);
        assert!(parse(&deep).is_err());
    }
}
