//! Reading shader source: bytes must be UTF-8 and of a sane size before the parser sees them.

use super::diagnostic::Diagnostic;

/// Largest shader source accepted (bytes). Real shaders are a few KB.
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// The UTF-8 byte-order mark some editors write first. It is not part of the program.
const BYTE_ORDER_MARK: &[u8] = b"\xEF\xBB\xBF";

/// The bytes after a leading byte-order mark, if there is one (what [`decode`] reads, and what
/// its offsets count from).
pub fn without_byte_order_mark(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BYTE_ORDER_MARK).unwrap_or(bytes)
}

/// Checks the bytes of a shader file, a leading byte-order mark skipped. A non-UTF-8 byte is an
/// error at its offset after the mark.
pub fn decode(bytes: &[u8]) -> Result<&str, Diagnostic> {
    let bytes = without_byte_order_mark(bytes);
    if bytes.len() > MAX_SOURCE_BYTES {
        return Err(Diagnostic::new(
            0..0,
            format!("shader source is over the limit of {MAX_SOURCE_BYTES} bytes"),
        ));
    }
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        // Report at the last valid character boundary so line/column point at the bad byte.
        Diagnostic::new(at..at, format!("invalid UTF-8 byte 0x{:02x} in shader source", bytes[at]))
            .with_label("this byte is not UTF-8")
    })
}
