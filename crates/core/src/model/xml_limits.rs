//! Limits checked on a URDF's text before the XML parser sees it: its size, and how deeply its
//! elements nest. The parser recurses once per level (100,000 levels overflow the stack) and
//! takes time quadratic in the depth; a real URDF nests about five levels
//! (`robot > link > visual > geometry > mesh`). The scan here is one linear pass that knows
//! just enough XML to count levels: comments, CDATA, processing instructions, declarations,
//! quoted attribute values and self-closing tags.

/// The largest URDF accepted (bytes). Meshes live in files of their own; the largest robot
/// descriptions in use are a few megabytes.
pub const MAX_URDF_BYTES: u64 = 32 << 20;

/// The deepest nesting of elements accepted.
pub const MAX_URDF_DEPTH: usize = 64;

/// Checks `text` against [`MAX_URDF_BYTES`] and [`MAX_URDF_DEPTH`]; the error says which limit
/// and where (1-based line).
pub(super) fn check(text: &str) -> Result<(), String> {
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(too_large(text.len() as u64));
    }
    let b = text.as_bytes();
    let (mut i, mut depth, mut line) = (0usize, 0usize, 1usize);
    // Advances `i` past the first occurrence of `end`, counting lines; false if none.
    let skip_past = |i: &mut usize, line: &mut usize, end: &[u8]| -> bool {
        while *i < b.len() {
            if b[*i..].starts_with(end) {
                *i += end.len();
                return true;
            }
            *line += (b[*i] == b'\n') as usize;
            *i += 1;
        }
        false
    };
    while i < b.len() {
        match b[i] {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b'<' => {
                let rest = &b[i..];
                let closed = if rest.starts_with(b"<!--") {
                    skip_past(&mut i, &mut line, b"-->")
                } else if rest.starts_with(b"<![CDATA[") {
                    skip_past(&mut i, &mut line, b"]]>")
                } else if rest.starts_with(b"<?") {
                    skip_past(&mut i, &mut line, b"?>")
                } else if rest.starts_with(b"<!") {
                    // A declaration (DOCTYPE), possibly with an internal subset in brackets.
                    let subset = rest.iter().position(|&c| c == b'>' || c == b'[');
                    if subset.is_some_and(|p| rest[p] == b'[') {
                        skip_past(&mut i, &mut line, b"]>")
                    } else {
                        skip_past(&mut i, &mut line, b">")
                    }
                } else if rest.starts_with(b"</") {
                    depth = depth.saturating_sub(1);
                    skip_past(&mut i, &mut line, b">")
                } else {
                    // An opening tag: to its '>' outside quotes; "/>" closes it at once.
                    let start_line = line;
                    let mut quote = None;
                    let mut self_closing = false;
                    i += 1;
                    let mut found = false;
                    while i < b.len() {
                        let c = b[i];
                        line += (c == b'\n') as usize;
                        i += 1;
                        match (quote, c) {
                            (Some(q), c) if c == q => quote = None,
                            (Some(_), _) => {}
                            (None, b'"' | b'\'') => quote = Some(c),
                            (None, b'>') => {
                                self_closing = b[i - 2] == b'/';
                                found = true;
                                break;
                            }
                            _ => {}
                        }
                    }
                    if found && !self_closing {
                        depth += 1;
                        if depth > MAX_URDF_DEPTH {
                            return Err(format!(
                                "elements nest more than {MAX_URDF_DEPTH} levels deep (line \
                                 {start_line}); a URDF needs about five \
                                 (robot > link > visual > geometry > mesh)"
                            ));
                        }
                    }
                    found
                };
                if !closed {
                    // Unterminated markup: the parser reports it with its own position.
                    return Ok(());
                }
            }
            _ => i += 1,
        }
    }
    Ok(())
}

/// The error for a file of `bytes` bytes over [`MAX_URDF_BYTES`].
pub(super) fn too_large(bytes: u64) -> String {
    format!(
        "{:.1} MiB is larger than the {} MiB a URDF may have (meshes belong in their own files)",
        bytes as f64 / (1u64 << 20) as f64,
        MAX_URDF_BYTES >> 20
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_levels_and_ignores_what_is_not_an_element() {
        let ok = r#"<?xml version="1.0"?>
<!DOCTYPE robot [ <!ENTITY x "y"> ]>
<robot name="r"><!-- <a><b><c> -->
  <link name="a>b"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <![CDATA[ <x><y><z> ]]>
</robot>"#;
        assert_eq!(check(ok), Ok(()));
        let nested = |n: usize| "<a>".repeat(n) + &"</a>".repeat(n);
        assert_eq!(check(&nested(MAX_URDF_DEPTH)), Ok(()));
        let e = check(&nested(MAX_URDF_DEPTH + 1)).unwrap_err();
        assert!(
            e.contains("more than 64 levels") && e.contains("line 1"),
            "{e}"
        );
        // Siblings do not add up: a thousand flat elements are one level.
        assert_eq!(check(&format!("<r>{}</r>", "<a></a>".repeat(1000))), Ok(()));
        let e = check(&format!("<r>\n\n{}", "<a x='>'>".repeat(100))).unwrap_err();
        assert!(e.contains("line 3"), "{e}");
    }

    #[test]
    fn a_deep_document_is_refused_quickly() {
        // 1.4 million levels (about 10 MB): refused at level 65, never parsed.
        let text = "<a>".repeat(1_400_000);
        let t = std::time::Instant::now();
        assert!(check(&text).is_err());
        assert!(t.elapsed().as_secs_f64() < 1.0);
    }
}
