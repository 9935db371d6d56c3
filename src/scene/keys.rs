//! Mapping keys and byte offsets of a TOML text back to line numbers, for error messages.

use toml::de::{DeTable, DeValue};

/// 1-based line number of a byte offset.
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// 1-based line of a dotted key path such as `dmp.tau` or `occluders[1].windows`, or of its
/// closest existing parent; 0 when not even the first segment exists.
pub fn line_of_key(text: &str, key: &str) -> usize {
    let Ok(root) = DeTable::parse(text) else {
        return 0;
    };
    let mut line = 0;
    let mut table = root.get_ref();
    let mut segments = key.split('.').peekable();
    while let Some(segment) = segments.next() {
        let (name, index) = split_index(segment);
        let Some((found_key, value)) = table.get_key_value(name) else {
            return line;
        };
        line = line_of_offset(text, found_key.span().start);
        let mut value = value;
        if let Some(index) = index {
            let Some(element) = value
                .get_ref()
                .as_array()
                .and_then(|array| array.get(index))
            else {
                return line;
            };
            line = line_of_offset(text, element.span().start);
            value = element;
        }
        if segments.peek().is_none() {
            return line;
        }
        match value.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => return line,
        }
    }
    line
}

fn split_index(segment: &str) -> (&str, Option<usize>) {
    match segment.split_once('[') {
        Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
        None => (segment, None),
    }
}
