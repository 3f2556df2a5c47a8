//! Command-line numbers checked as clap parses them, so a bad one is refused by its flag's name.

/// `text` as an f32 that `ok` accepts, or "`text` is not `what`".
pub(crate) fn f32_where(text: &str, ok: impl Fn(f32) -> bool, what: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(v) if ok(v) => Ok(v),
        _ => Err(format!("{text:?} is not {what}")),
    }
}
