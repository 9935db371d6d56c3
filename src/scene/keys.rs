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

/// The dotted path of the innermost key whose name or value covers byte `offset` (where a type
/// error points), e.g. `robot.initial_q` or `occluders[1].windows`.
pub fn key_at_offset(text: &str, offset: usize) -> Option<String> {
    let root = DeTable::parse(text).ok()?;
    key_in_table(root.get_ref(), offset, "")
}

fn key_in_table(table: &DeTable<'_>, offset: usize, prefix: &str) -> Option<String> {
    table.iter().find_map(|(key, value)| {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        let covers = |span: std::ops::Range<usize>| span.contains(&offset);
        if covers(key.span()) {
            return Some(path);
        }
        let inner = match value.get_ref() {
            DeValue::Table(inner) => key_in_table(inner, offset, &path),
            DeValue::Array(items) => items.iter().enumerate().find_map(|(i, item)| {
                let indexed = format!("{path}[{i}]");
                match item.get_ref() {
                    DeValue::Table(inner) => key_in_table(inner, offset, &indexed),
                    _ => None,
                }
            }),
            _ => None,
        };
        inner.or_else(|| covers(value.span()).then_some(path))
    })
}
