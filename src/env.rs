//! Environment variables lumel reads. A variable that is set but cannot be parsed is a
//! usage error quoting its name and value (exit 2), never silently ignored: a batch
//! job with `JOB_COMPLETION_INDEX=abc` must not bake some other band.

use crate::error::{Error, Result};

/// `name`'s value parsed by `parse`; None when unset (or empty); a usage error saying
/// `expected` when set to something `parse` refuses.
pub fn parsed<T>(
    name: &str,
    expected: &str,
    parse: impl Fn(&str) -> Option<T>,
) -> Result<Option<T>> {
    match std::env::var(name) {
        Ok(v) if v.trim().is_empty() => Ok(None),
        Ok(v) => parse(v.trim())
            .map(Some)
            .ok_or_else(|| Error::Usage(format!("{name}={v:?}: expected {expected}"))),
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(Error::Usage(format!(
            "{name}={v:?}: not valid text; expected {expected}"
        ))),
    }
}

/// A whole number ≥ 0, as batch engines set band indices.
pub fn index(name: &str) -> Result<Option<u32>> {
    parsed(name, "a whole number ≥ 0", |v| v.parse().ok())
}

/// `0` or `1` (a switch such as `LUMEL_VALIDATION`).
pub fn switch(name: &str) -> Result<bool> {
    Ok(parsed(name, "0 or 1", |v| match v {
        "0" => Some(false),
        "1" => Some(true),
        _ => None,
    })?
    .unwrap_or(false))
}

/// The folder lumel keeps what it learns about this machine in (the Vulkan pipeline
/// cache, `auto`'s calibration): `LUMEL_CACHE_DIR`, else `$XDG_CACHE_HOME/lumel`, else
/// `$HOME/.cache/lumel`; None when `LUMEL_CACHE_DIR=off` or no home is known. Losing it
/// only costs time: everything in it is measured again.
pub fn cache_dir() -> Option<std::path::PathBuf> {
    use std::path::PathBuf;
    match std::env::var_os("LUMEL_CACHE_DIR") {
        Some(d) if d == "off" => None,
        Some(d) => Some(PathBuf::from(d)),
        None => match std::env::var_os("XDG_CACHE_HOME") {
            Some(x) if !x.is_empty() => Some(PathBuf::from(x).join("lumel")),
            _ => Some(PathBuf::from(std::env::var_os("HOME")?).join(".cache/lumel")),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_but_unparsable_is_an_error_naming_the_variable() {
        // A name no other test sets.
        std::env::set_var("LUMEL_TEST_ENV_INDEX", "abc");
        let e = index("LUMEL_TEST_ENV_INDEX").unwrap_err().to_string();
        assert!(e.contains("LUMEL_TEST_ENV_INDEX=\"abc\""), "{e}");
        std::env::set_var("LUMEL_TEST_ENV_INDEX", "7");
        assert_eq!(index("LUMEL_TEST_ENV_INDEX").unwrap(), Some(7));
        std::env::remove_var("LUMEL_TEST_ENV_INDEX");
        assert_eq!(index("LUMEL_TEST_ENV_INDEX").unwrap(), None);
    }
}
