//! `wavepath compare`: an image's error against a reference.

use anyhow::Result;
use std::path::{Path, PathBuf};
use wavepath::compare::{Comparison, compare, compare_where, is_lit_non_emitter};
use wavepath::image::Image;

/// The arguments of `wavepath compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// The image to judge.
    a: PathBuf,
    /// The reference.
    b: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// `wavepath compare`: the error over all pixels and over the lit non-emitters, and the
/// relMSE the image's own variance layer predicts, as text or one JSON object.
pub fn compare_command(args: CompareArgs) -> Result<()> {
    let a = Image::read_exr(&args.a)?;
    let b = Image::read_exr(&args.b)?;
    let all = compare(&a, &b)?;
    let lit = compare_where(&a, &b, is_lit_non_emitter)?;
    let predicted = Image::read_exr_layer(&args.a, "variance")?
        .map(|variance| wavepath::compare::variance_relmse(&variance, &b))
        .transpose()?;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "all": all,
                "lit_non_emitter": lit,
                "variance_relmse": predicted,
            })
        );
        return Ok(());
    }
    print_comparison("all pixels", &all, &args.b);
    print_comparison("lit non-emitter pixels (reference <= 1)", &lit, &args.b);
    if let Some(predicted) = predicted {
        // Identical images (a render against itself, or two builds that must agree) have
        // no measured error to put the prediction beside.
        let share = if all.relmse > 0.0 {
            format!("{:.1}% of the measured", 100.0 * predicted / all.relmse)
        } else {
            "the images are identical: no measured error to compare it with".to_string()
        };
        println!(
            "{}'s variance layer predicts relMSE {predicted:.6e} ({share}; \
             for an unbiased render near 100%, the rest is bias or the reference's own error)",
            args.a.display(),
        );
    }
    Ok(())
}

/// Prints one comparison as the text report's block.
fn print_comparison(label: &str, c: &Comparison, reference: &Path) {
    println!(
        "{label} ({} pixels) against {}:",
        c.pixels,
        reference.display()
    );
    println!("  RMSE    {:.6e}", c.rmse);
    println!("  relMSE  {:.6e}", c.relmse);
    println!(
        "  bias    R {:+.4e} ({:+.3}%)  G {:+.4e} ({:+.3}%)  B {:+.4e} ({:+.3}%)",
        c.bias[0],
        100.0 * c.relative_bias[0],
        c.bias[1],
        100.0 * c.relative_bias[1],
        c.bias[2],
        100.0 * c.relative_bias[2]
    );
    println!(
        "  fireflies: the worst {}% of pixels carry {:.1}% of the relMSE",
        100.0 * wavepath::compare::FIREFLY_FRACTION,
        100.0 * c.firefly_share
    );
}
