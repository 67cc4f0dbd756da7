//! Checks an MTL file before tobj reads it.
//!
//! tobj 4.0.5 panics (rather than returning an error) on a colour line with fewer than
//! three numbers, such as `Kd 0.5`. Checking the colour and scalar statements first turns
//! every such file into a clear error naming the line.

/// Colour statements: three numbers (tobj panics on fewer for the first four; wavepath
/// reads `Tf` itself).
const COLOUR_KEYS: [&str; 5] = ["Ka", "Kd", "Ks", "Ke", "Tf"];
/// Statements of one number (wavepath reads `Pr` itself).
const SCALAR_KEYS: [&str; 4] = ["Ns", "Ni", "d", "Pr"];

/// The first problem in MTL `text`, as "line N: what is wrong", or `None` when tobj can
/// read it without panicking and every colour and scalar is a finite number.
pub fn first_problem(text: &str) -> Option<String> {
    for (index, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let wanted = if COLOUR_KEYS.contains(&key) {
            3
        } else if SCALAR_KEYS.contains(&key) {
            1
        } else {
            continue;
        };
        let values: Vec<&str> = words.take(wanted).collect();
        let numbers: Vec<f32> = values
            .iter()
            .filter_map(|w| w.parse::<f32>().ok())
            .collect();
        let line_no = index + 1;
        if values.len() < wanted {
            return Some(format!(
                "line {line_no}: `{key}` needs {wanted} number(s), found {}",
                values.len()
            ));
        }
        if numbers.len() < wanted {
            return Some(format!(
                "line {line_no}: `{key}` has a value that is not a number"
            ));
        }
        if numbers.iter().any(|v| !v.is_finite()) {
            return Some(format!(
                "line {line_no}: `{key}` has a NaN or infinite value"
            ));
        }
        if COLOUR_KEYS.contains(&key) && numbers.iter().any(|v| *v < 0.0) {
            return Some(format!("line {line_no}: `{key}` has a negative value"));
        }
        if key == "Ni" && numbers[0] <= 0.0 {
            return Some(format!(
                "line {line_no}: `Ni` (index of refraction) must be positive"
            ));
        }
        if key == "Pr" && !(0.0..=1.0).contains(&numbers[0]) {
            return Some(format!(
                "line {line_no}: `Pr` (roughness) must be in [0, 1]"
            ));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::first_problem;

    #[test]
    fn short_colour_is_a_problem_not_a_panic() {
        let p = first_problem("newmtl a\nKd 0.5\n").expect("problem");
        assert!(p.starts_with("line 2:"), "{p}");
    }

    #[test]
    fn well_formed_file_passes() {
        assert_eq!(
            first_problem("# c\nnewmtl a\nKd 0.5 0.5 0.5\nKe 0 0 0\nNs 10\nillum 2\n"),
            None
        );
    }

    #[test]
    fn non_numbers_and_non_finite_values_are_problems() {
        assert!(first_problem("Kd 1 x 1").is_some());
        assert!(first_problem("Ke 1 inf 1").is_some());
        assert!(first_problem("Kd -1 0 0").is_some());
        assert!(first_problem("Tf 1 1").is_some());
        assert!(first_problem("Ni 0").is_some());
        assert!(first_problem("Pr 1.5").is_some());
        assert_eq!(first_problem("Tf 0.9 1 1\nNi 1.5\nPr 0.3\nillum 7"), None);
    }
}
