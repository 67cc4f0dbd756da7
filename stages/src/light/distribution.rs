//! Piecewise-constant distributions on [0, 1) and on the unit square, for importance
//! sampling tabulated functions (pbrt-v4's `PiecewiseConstant1D` / `2D`).

/// A density proportional to a non-negative step function with `n` equal steps on [0, 1).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    func: Vec<f32>,
    /// cdf[i] = ∫₀^{i/n} of the normalised density; cdf[n] = 1.
    cdf: Vec<f32>,
    integral: f32,
}

impl Distribution1D {
    /// The distribution of `func` (non-negative, finite). An all-zero function becomes
    /// uniform, so sampling never divides by zero.
    pub fn new(func: &[f32]) -> Self {
        let n = func.len().max(1);
        let mut func: Vec<f32> = func.iter().map(|v| v.max(0.0)).collect();
        func.resize(n, 0.0);
        let mut cdf = Vec::with_capacity(n + 1);
        let mut running = 0.0f64;
        cdf.push(0.0);
        for v in &func {
            running += f64::from(*v) / n as f64;
            cdf.push(running as f32);
        }
        let integral = running as f32;
        if integral > 0.0 {
            for c in &mut cdf {
                *c /= integral;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f32 / n as f32;
            }
            func.iter_mut().for_each(|v| *v = 1.0);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Self {
            func,
            cdf,
            integral: if integral > 0.0 { integral } else { 1.0 },
        }
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Whether the distribution has no steps (never: [`Distribution1D::new`] makes at least one).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// ∫₀¹ of the (clamped) function.
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// A point x in [0, 1) with density `pdf(x)`, and its step index.
    #[inline(always)]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        let i = (self.cdf.partition_point(|&c| c <= u) - 1).min(n - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let offset = if width > 0.0 {
            (u - self.cdf[i]) / width
        } else {
            0.5
        };
        // Strictly inside (0, 1): an end point can be a pole of a spherical map, where
        // the density per solid angle is 0 or undefined.
        let x = ((i as f32 + offset.clamp(0.0, 1.0)) / n as f32)
            .clamp(f32::EPSILON, 1.0 - f32::EPSILON);
        (x, self.func[i] / self.integral, i)
    }

    /// The density at x in [0, 1).
    #[inline(always)]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.func.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        self.func[i] / self.integral
    }
}

/// A density on the unit square proportional to a step function on a `width` × `height`
/// grid: a marginal distribution over rows and one conditional distribution per row.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `func`, row-major, `width` values per row.
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let rows: Vec<Distribution1D> = (0..height)
            .map(|y| Distribution1D::new(&func[y * width..(y + 1) * width]))
            .collect();
        let marginal = Distribution1D::new(
            &rows
                .iter()
                .map(Distribution1D::integral)
                .collect::<Vec<_>>(),
        );
        Self { rows, marginal }
    }

    /// A point (u, v) in the unit square (u along a row, v across rows) and its density.
    #[inline(always)]
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (v, pdf_v, row) = self.marginal.sample(u[1]);
        let (x, pdf_u, _) = self.rows[row].sample(u[0]);
        ([x, v], pdf_u * pdf_v)
    }

    /// The density at (u, v).
    #[inline(always)]
    pub fn pdf(&self, uv: [f32; 2]) -> f32 {
        let h = self.rows.len();
        let row = ((uv[1] * h as f32) as usize).min(h - 1);
        self.marginal.pdf(uv[1]) * self.rows[row].pdf(uv[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_dimensional_density_matches_the_function() {
        let d = Distribution1D::new(&[1.0, 3.0, 0.0, 4.0]);
        assert!((d.integral() - 2.0).abs() < 1e-6);
        assert!((d.pdf(0.3) - 1.5).abs() < 1e-6);
        assert_eq!(d.pdf(0.6), 0.0);
        // Step 1 holds u in [0.125, 0.5).
        let (x, pdf, i) = d.sample(0.4);
        assert_eq!(i, 1);
        assert!((0.25..0.5).contains(&x) && (pdf - 1.5).abs() < 1e-6);
        // The zero step's cdf interval is empty: u = 0.5 goes on to step 3.
        assert_eq!(d.sample(0.5).2, 3);
    }

    #[test]
    fn zero_function_is_uniform() {
        let d = Distribution1D::new(&[0.0, 0.0]);
        assert!((d.pdf(0.7) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn two_dimensional_density_integrates_to_one() {
        let f: Vec<f32> = (0..12).map(|i| (i % 5) as f32).collect();
        let d = Distribution2D::new(&f, 4, 3);
        let mut total = 0.0;
        for y in 0..3 {
            for x in 0..4 {
                total += d.pdf([(x as f32 + 0.5) / 4.0, (y as f32 + 0.5) / 3.0]) / 12.0;
            }
        }
        assert!((total - 1.0).abs() < 1e-5, "{total}");
        let ([u, v], pdf) = d.sample([0.3, 0.6]);
        assert!((d.pdf([u, v]) - pdf).abs() < 1e-4);
    }
}
