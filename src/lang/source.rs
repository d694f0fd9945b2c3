//! Reading shader source: bytes must be UTF-8 and of a sane size before the parser sees them.

use super::diagnostic::Diagnostic;

/// Largest shader source accepted (bytes). Real shaders are a few KB.
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// Checks the bytes of a shader file. A non-UTF-8 byte is an error at its offset.
pub fn decode(bytes: &[u8]) -> Result<&str, Diagnostic> {
    if bytes.len() > MAX_SOURCE_BYTES {
        return Err(Diagnostic::new(
            0..0,
            format!("shader source is {} bytes; the limit is {MAX_SOURCE_BYTES}", bytes.len()),
        ));
    }
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        // Report at the last valid character boundary so line/column point at the bad byte.
        Diagnostic::new(at..at, format!("invalid UTF-8 byte 0x{:02x} in shader source", bytes[at]))
            .with_label("this byte is not UTF-8")
    })
}
