//! Locating values of parsed TOML files, so that errors can name the line at fault.

/// 1-based line of byte `offset` in `text` (offsets past the end give the last line).
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    #[test]
    fn lines() {
        let t = "a = 1\nb = 2\n\nc = 3";
        assert_eq!(super::line_of(t, 0), 1);
        assert_eq!(super::line_of(t, 6), 2);
        assert_eq!(super::line_of(t, t.find('c').unwrap()), 4);
        assert_eq!(super::line_of(t, 1000), 4);
    }
}
