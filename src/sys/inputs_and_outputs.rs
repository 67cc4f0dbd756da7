//! An output must never replace one of the files the same command reads: a render's `--out`
//! equal to its `--reference`, a PNG beside `--out` named like a texture, a merge's `--out`
//! that is one of its parts. The check runs before any work, so nothing is lost either.

use anyhow::{Result, bail};
use std::path::Path;

/// Refuses any `(path, flag)` of `outputs` that names the same file as one of `inputs`
/// (after symbolic links; on Unix, hard links too), or the same file as another output.
/// Outputs that do not exist yet cannot be inputs, and are only compared among themselves.
pub fn refuse_outputs_over_inputs(outputs: &[(&Path, &str)], inputs: &[&Path]) -> Result<()> {
    for (i, &(output, flag)) in outputs.iter().enumerate() {
        if let Some(input) = inputs.iter().find(|input| same_file(output, input)) {
            bail!(
                "{flag} {} is {}, a file this command reads: choose another output path",
                output.display(),
                if input == &output {
                    "one of its inputs".to_string()
                } else {
                    format!("the same file as its input {}", input.display())
                }
            );
        }
        if let Some(&(other, other_flag)) = outputs[..i]
            .iter()
            .find(|(other, _)| other == &output || same_file(output, other))
        {
            bail!(
                "{flag} {} and {other_flag} {} are the same file",
                output.display(),
                other.display()
            );
        }
    }
    Ok(())
}

/// Whether `a` and `b` both exist and are one file.
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(ca), Ok(cb)) if ca == cb
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_naming_an_input_or_each_other_are_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let input = dir.path().join("in.exr");
        std::fs::write(&input, b"x").expect("write");
        let link = dir.path().join("link.exr");
        std::fs::hard_link(&input, &link).expect("hard link");
        let new = dir.path().join("new.exr");
        let refused = |outputs: &[(&Path, &str)]| {
            refuse_outputs_over_inputs(outputs, &[input.as_path()]).is_err()
        };
        assert!(refused(&[(&input, "--out")]));
        assert!(refused(&[(&link, "--out")]), "a hard link is the same file");
        assert!(refused(&[(&new, "--out"), (&new, "--checkpoint")]));
        assert!(!refused(&[(&new, "--out")]));
        let text = refuse_outputs_over_inputs(&[(&input, "--out")], &[input.as_path()])
            .expect_err("refused")
            .to_string();
        assert!(text.contains("--out") && text.contains("in.exr"), "{text}");
    }
}
