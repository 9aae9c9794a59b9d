//! A small XML reader, just enough for VTK XML files (`.vtu`, `.vti`, `.pvd`): elements,
//! attributes (with the predefined and numeric entities), comments, processing instructions,
//! and the opaque `<AppendedData>` section that VTK fills with raw bytes. Text content is not
//! copied: each element records the byte range of its content in the source.

use std::ops::Range;

/// Deepest element nesting accepted (VTK files nest about six deep).
const MAX_DEPTH: usize = 64;

/// One element of the document.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    /// Tag name.
    pub name: String,
    /// Attributes in document order, values with entities decoded.
    pub attrs: Vec<(String, String)>,
    /// Child elements in document order.
    pub children: Vec<Element>,
    /// Byte range of everything between the start tag and the end tag (empty for `<a/>`).
    pub content: Range<usize>,
    /// Byte offset of the start tag.
    pub offset: usize,
    /// Byte offset just past the end tag (or past `/>`).
    pub end: usize,
}

impl Element {
    /// The value of attribute `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    /// The first child element called `name`.
    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// The element's own text: its content without its child elements (VTK puts
    /// `<InformationKey>` elements inside data arrays, after the values).
    pub fn text<'s>(&self, src: &'s [u8]) -> std::borrow::Cow<'s, [u8]> {
        if self.children.is_empty() {
            return std::borrow::Cow::Borrowed(&src[self.content.clone()]);
        }
        let mut out = Vec::with_capacity(self.content.len());
        let mut from = self.content.start;
        for c in &self.children {
            out.extend_from_slice(&src[from..c.offset]);
            out.push(b' ');
            from = c.end;
        }
        out.extend_from_slice(&src[from..self.content.end]);
        std::borrow::Cow::Owned(out)
    }

    /// All child elements called `name`.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// 1-based line number of byte `offset` in `src`.
pub(crate) fn line_of(src: &[u8], offset: usize) -> usize {
    1 + src[..offset.min(src.len())].iter().filter(|&&b| b == b'\n').count()
}

fn find(src: &[u8], from: usize, pat: &[u8]) -> Option<usize> {
    if from > src.len() {
        return None;
    }
    src[from..].windows(pat.len()).position(|w| w == pat).map(|p| p + from)
}

fn is_name_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b':') || b >= 0x80
}

fn decode_entities(raw: &str) -> Result<String, String> {
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        let after = &rest[amp + 1..];
        let semi = after.find(';').ok_or_else(|| format!("unterminated entity in {raw:?}"))?;
        let entity = &after[..semi];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x").or_else(|| entity.strip_prefix("#X")) {
                    u32::from_str_radix(hex, 16).ok()
                } else if let Some(dec) = entity.strip_prefix('#') {
                    dec.parse().ok()
                } else {
                    None
                };
                code.and_then(char::from_u32).ok_or_else(|| format!("unknown entity &{entity}; in {raw:?}"))?
            }
        };
        out.push(c);
        rest = &after[semi + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Parses a start tag beginning at `src[at] == b'<'`. Returns the element (content still empty),
/// whether it closed itself (`/>`), and the offset just past the tag.
fn start_tag(src: &[u8], at: usize) -> Result<(Element, bool, usize), String> {
    let mut i = at + 1;
    let name_start = i;
    while i < src.len() && is_name_byte(src[i]) {
        i += 1;
    }
    if i == name_start {
        return Err("expected an element name after '<'".into());
    }
    let name = String::from_utf8_lossy(&src[name_start..i]).into_owned();
    let mut attrs = Vec::new();
    loop {
        while i < src.len() && src[i].is_ascii_whitespace() {
            i += 1;
        }
        match src.get(i) {
            None => return Err(format!("start tag <{name}> is not closed")),
            Some(b'>') => {
                let el = Element { name, attrs, children: Vec::new(), content: i + 1..i + 1, offset: at, end: 0 };
                return Ok((el, false, i + 1));
            }
            Some(b'/') => {
                if src.get(i + 1) != Some(&b'>') {
                    return Err(format!("expected '/>' in <{name}>"));
                }
                let el = Element { name, attrs, children: Vec::new(), content: i + 2..i + 2, offset: at, end: i + 2 };
                return Ok((el, true, i + 2));
            }
            Some(_) => {}
        }
        let key_start = i;
        while i < src.len() && is_name_byte(src[i]) {
            i += 1;
        }
        if i == key_start {
            return Err(format!("unexpected character {:?} in <{name}>", src[i] as char));
        }
        let key = String::from_utf8_lossy(&src[key_start..i]).into_owned();
        while i < src.len() && src[i].is_ascii_whitespace() {
            i += 1;
        }
        if src.get(i) != Some(&b'=') {
            return Err(format!("attribute {key} of <{name}> has no value"));
        }
        i += 1;
        while i < src.len() && src[i].is_ascii_whitespace() {
            i += 1;
        }
        let quote = match src.get(i) {
            Some(&q) if q == b'"' || q == b'\'' => q,
            _ => return Err(format!("value of attribute {key} of <{name}> is not quoted")),
        };
        let value_start = i + 1;
        let end = src[value_start..]
            .iter()
            .position(|&b| b == quote)
            .map(|p| p + value_start)
            .ok_or_else(|| format!("value of attribute {key} of <{name}> is not closed"))?;
        let raw = std::str::from_utf8(&src[value_start..end])
            .map_err(|_| format!("value of attribute {key} of <{name}> is not UTF-8"))?;
        if attrs.iter().any(|(k, _)| *k == key) {
            return Err(format!("attribute {key} given twice in <{name}>"));
        }
        attrs.push((key, decode_entities(raw)?));
        i = end + 1;
    }
}

/// Parses `src` and returns its root element. Errors say what is wrong and on which line.
pub(crate) fn parse(src: &[u8]) -> Result<Element, String> {
    let at_line = |offset: usize, what: String| format!("line {}: {what}", line_of(src, offset));
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    // Skip a UTF-8 byte order mark.
    let mut i = if src.starts_with(b"\xEF\xBB\xBF") { 3 } else { 0 };
    while i < src.len() {
        if src[i] != b'<' {
            if stack.is_empty() && !src[i].is_ascii_whitespace() {
                return Err(at_line(i, "text outside the root element".into()));
            }
            i = src[i..].iter().position(|&b| b == b'<').map_or(src.len(), |p| p + i);
            continue;
        }
        let rest = &src[i..];
        if rest.starts_with(b"<?") {
            i = find(src, i, b"?>").ok_or_else(|| at_line(i, "unterminated <?".into()))? + 2;
        } else if rest.starts_with(b"<!--") {
            i = find(src, i + 4, b"-->").ok_or_else(|| at_line(i, "unterminated comment".into()))? + 3;
        } else if rest.starts_with(b"<![CDATA[") {
            if stack.is_empty() {
                return Err(at_line(i, "CDATA outside the root element".into()));
            }
            i = find(src, i, b"]]>").ok_or_else(|| at_line(i, "unterminated CDATA".into()))? + 3;
        } else if rest.starts_with(b"<!") {
            i = find(src, i, b">").ok_or_else(|| at_line(i, "unterminated <!".into()))? + 1;
        } else if rest.starts_with(b"</") {
            let close = find(src, i, b">").ok_or_else(|| at_line(i, "unterminated end tag".into()))?;
            let name = String::from_utf8_lossy(&src[i + 2..close]).trim().to_string();
            let mut el = stack.pop().ok_or_else(|| at_line(i, format!("</{name}> without a start tag")))?;
            if el.name != name {
                return Err(at_line(i, format!("</{name}> closes <{}>", el.name)));
            }
            el.content.end = i;
            el.end = close + 1;
            match stack.last_mut() {
                Some(parent) => parent.children.push(el),
                None => root = Some(el),
            }
            i = close + 1;
        } else {
            if root.is_some() && stack.is_empty() {
                return Err(at_line(i, "a second root element".into()));
            }
            let (mut el, closed, next) = start_tag(src, i).map_err(|e| at_line(i, e))?;
            i = next;
            if !closed && el.name == "AppendedData" {
                // Raw bytes follow: the section ends at the last end tag of its name.
                let end = src
                    .windows(b"</AppendedData>".len())
                    .rposition(|w| w == b"</AppendedData>")
                    .filter(|&e| e >= i)
                    .ok_or_else(|| at_line(el.offset, "<AppendedData> is not closed".into()))?;
                el.content.end = end;
                i = end + b"</AppendedData>".len();
                el.end = i;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            } else if closed {
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            } else {
                if stack.len() >= MAX_DEPTH {
                    return Err(at_line(el.offset, format!("elements nested deeper than {MAX_DEPTH}")));
                }
                el.content = i..i;
                stack.push(el);
            }
        }
    }
    if let Some(open) = stack.last() {
        return Err(at_line(open.offset, format!("<{}> is not closed (file truncated?)", open.name)));
    }
    root.ok_or_else(|| "no XML element found".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_elements_attributes_content_and_skips_comments() {
        let src = b"<?xml version=\"1.0\"?>\n<!-- note -->\n<A x=\"1\" y='a &amp; b &#65;'>\n <B/><C n=\"2\">text</C>\n</A>\n";
        let a = parse(src).unwrap();
        assert_eq!(a.name, "A");
        assert_eq!(a.attr("x"), Some("1"));
        assert_eq!(a.attr("y"), Some("a & b A"));
        assert_eq!(a.children.len(), 2);
        let c = a.child("C").unwrap();
        assert_eq!(&src[c.content.clone()], b"text");
        assert_eq!(a.child("B").unwrap().content.len(), 0);
        assert_eq!(a.children_named("C").count(), 1);
        assert_eq!(&src[c.offset..c.end], b"<C n=\"2\">text</C>");
        let d = parse(b"<D>1 2<K><V>9</V></K>3 <K/>4</D>").unwrap();
        assert_eq!(&d.text(b"<D>1 2<K><V>9</V></K>3 <K/>4</D>")[..], b"1 2 3  4");
    }

    #[test]
    fn appended_data_is_opaque() {
        let mut src = b"<V><AppendedData encoding=\"raw\">_".to_vec();
        src.extend_from_slice(&[0, b'<', b'/', b'x', b'>', 255, b'<']);
        src.extend_from_slice(b"</AppendedData></V>");
        let v = parse(&src).unwrap();
        let ad = v.child("AppendedData").unwrap();
        assert_eq!(&src[ad.content.clone()], &[b'_', 0, b'<', b'/', b'x', b'>', 255, b'<']);
    }

    #[test]
    fn reports_broken_documents_with_line_numbers() {
        for (src, needle) in [
            ("<A>\n<B>\n</A>", "line 3: </A> closes <B>"),
            ("<A>\n<B>", "line 2: <B> is not closed"),
            ("<A x=1/>", "not quoted"),
            ("<A></A><B/>", "second root"),
            ("", "no XML element"),
            ("<A x=\"&bogus;\"/>", "unknown entity"),
        ] {
            let e = parse(src.as_bytes()).unwrap_err();
            assert!(e.contains(needle), "{src:?}: {e}");
        }
        let deep = "<a>".repeat(1000);
        assert!(parse(deep.as_bytes()).unwrap_err().contains("nested deeper"));
    }
}
