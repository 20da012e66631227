//! The radial basis function classifier behind `model NAME = rbf_classifier(...)`:
//! reading its CSV data, training (seeded k-means centres, a width from the
//! centres' spread, output weights by least squares), and classifying.
//!
//! Training runs when a program is prepared; it is deterministic for a given
//! seed. Inputs are normalised with the minimum and maximum of the training
//! rows (validation rows never influence the model).

use nalgebra::DMatrix;
use rand::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;

/// Labelled rows: `inputs[i]` has `n_inputs` values, `classes[i] < n_classes`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub inputs: Vec<Vec<f64>>,
    pub classes: Vec<usize>,
}

/// A problem in a CSV file, at a 1-based line and column (column counts fields).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CsvError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// Reads rows of `n_inputs` numbers followed by a class index in `0..n_classes`.
/// A first line that is not numeric is taken as a header; blank lines and
/// lines starting with `#` are skipped.
pub fn parse_csv(text: &str, n_inputs: usize, n_classes: usize) -> Result<Dataset, CsvError> {
    let mut res = Dataset {
        inputs: Vec::new(),
        classes: Vec::new(),
    };
    let mut seen_data = false;
    for (idx, raw) in text.lines().enumerate() {
        let line_no = idx + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !seen_data && fields.iter().any(|f| f.parse::<f64>().is_err()) && res.inputs.is_empty() {
            // A header line: only the first non-blank line may be one.
            seen_data = true;
            if fields.len() != n_inputs + 1 {
                return Err(CsvError {
                    line: line_no,
                    column: 1,
                    message: format!(
                        "the header has {} columns, expected {} ({} inputs and a class)",
                        fields.len(),
                        n_inputs + 1,
                        n_inputs
                    ),
                });
            }
            continue;
        }
        seen_data = true;
        if fields.len() != n_inputs + 1 {
            return Err(CsvError {
                line: line_no,
                column: fields.len().min(n_inputs + 1) + 1,
                message: format!(
                    "this row has {} columns, expected {} ({} inputs and a class)",
                    fields.len(),
                    n_inputs + 1,
                    n_inputs
                ),
            });
        }
        let mut row = Vec::with_capacity(n_inputs);
        for (col, field) in fields[..n_inputs].iter().enumerate() {
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    return Err(CsvError {
                        line: line_no,
                        column: col + 1,
                        // Never the field's text: the file may be anything the
                        // path reached, and the message may end up in public CI logs.
                        message: "the field is not a finite number".to_string(),
                    });
                }
            }
        }
        let class_field = fields[n_inputs];
        let class = match class_field.parse::<usize>() {
            Ok(c) if c < n_classes => c,
            Ok(c) => {
                return Err(CsvError {
                    line: line_no,
                    column: n_inputs + 1,
                    message: format!(
                        "class {c} is out of range: classes are 0..{}",
                        n_classes - 1
                    ),
                })
            }
            Err(_) => {
                return Err(CsvError {
                    line: line_no,
                    column: n_inputs + 1,
                    message: format!(
                        "the class field is not a class index (0..{})",
                        n_classes.saturating_sub(1)
                    ),
                })
            }
        };
        res.inputs.push(row);
        res.classes.push(class);
    }
    Ok(res)
}

/// How to train: the first `train` rows train, the next `validate` rows validate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RbfConfig {
    pub centers: usize,
    pub train: usize,
    pub validate: usize,
    pub seed: u64,
}

/// A trained classifier.
#[derive(Clone, Debug, Serialize)]
pub struct RbfClassifier {
    pub n_inputs: usize,
    pub n_classes: usize,
    /// Per-input minimum and range of the training rows (range 1 for a constant input).
    pub input_min: Vec<f64>,
    pub input_range: Vec<f64>,
    /// Centres in normalised input space, row after row.
    pub centres: Vec<Vec<f64>>,
    /// Kernel width: activation = exp(-|x - c|^2 / (2 sigma^2)).
    pub sigma: f64,
    /// `(1 + centres) x classes`, bias first.
    #[serde(skip)]
    pub weights: DMatrix<f64>,
    pub train_accuracy: f64,
    pub validation_accuracy: f64,
    /// Rows trained on and validated on.
    pub train_rows: usize,
    pub validation_rows: usize,
}

impl RbfClassifier {
    /// The class with the highest score (lowest index on ties).
    pub fn classify(&self, input: &[f64]) -> usize {
        let phi = self.features(input);
        let mut best = 0;
        let mut best_score = f64::NEG_INFINITY;
        for c in 0..self.n_classes {
            let score: f64 = (0..phi.len()).map(|k| phi[k] * self.weights[(k, c)]).sum();
            if score > best_score {
                best_score = score;
                best = c;
            }
        }
        best
    }

    fn features(&self, input: &[f64]) -> Vec<f64> {
        let x: Vec<f64> = (0..self.n_inputs)
            .map(|i| {
                (input.get(i).copied().unwrap_or(0.0) - self.input_min[i]) / self.input_range[i]
            })
            .collect();
        let mut phi = Vec::with_capacity(self.centres.len() + 1);
        phi.push(1.0);
        let denom = 2.0 * self.sigma * self.sigma;
        for c in &self.centres {
            let d2: f64 = c.iter().zip(&x).map(|(a, b)| (a - b) * (a - b)).sum();
            phi.push(crate::detmath::exp(-d2 / denom));
        }
        phi
    }

    /// Output weights by least squares on one-hot targets, with a small ridge
    /// so that nearly coincident centres cannot make the system singular.
    fn fit(&mut self, inputs: &[Vec<f64>], classes: &[usize]) -> Result<(), String> {
        let k = self.centres.len() + 1;
        let mut phi = DMatrix::zeros(inputs.len(), k);
        for (r, row) in inputs.iter().enumerate() {
            for (c, f) in self.features(row).into_iter().enumerate() {
                phi[(r, c)] = f;
            }
        }
        let targets = DMatrix::from_fn(inputs.len(), self.n_classes, |r, c| {
            if classes[r] == c {
                1.0
            } else {
                0.0
            }
        });
        let lhs = phi.transpose() * &phi + DMatrix::identity(k, k) * 1e-3;
        let rhs = phi.transpose() * targets;
        self.weights = lhs
            .cholesky()
            .map(|ch| ch.solve(&rhs))
            .ok_or("the training system is singular; use fewer centres")?;
        Ok(())
    }

    fn accuracy(&self, inputs: &[Vec<f64>], classes: &[usize]) -> f64 {
        if inputs.is_empty() {
            return 0.0;
        }
        let hits = inputs
            .iter()
            .zip(classes)
            .filter(|(x, c)| self.classify(x) == **c)
            .count();
        hits as f64 / inputs.len() as f64
    }
}

/// The most classes a classifier may have.
pub const MAX_CLASSES: usize = 1000;

/// Trains on the first `config.train` rows and reports accuracy on the next `config.validate`.
pub fn train(data: &Dataset, n_classes: usize, config: RbfConfig) -> Result<RbfClassifier, String> {
    // The output layer is (centres + 1) x classes: bound it before allocating,
    // so a typo such as `classes: 3000000000` is a diagnostic, not an abort.
    if n_classes == 0 || n_classes > MAX_CLASSES {
        return Err(format!(
            "`classes` must be between 1 and {MAX_CLASSES}, not {n_classes}"
        ));
    }
    let n_rows = data.inputs.len();
    let declared = config.train.saturating_add(config.validate);
    if declared > n_rows {
        return Err(format!(
            "the data has {n_rows} rows, but {} are declared ({} to train, {} to validate)",
            declared, config.train, config.validate
        ));
    }
    if config.centers == 0 || config.centers > config.train {
        return Err(format!(
            "`centers` must be between 1 and the number of training rows ({})",
            config.train
        ));
    }
    let n_inputs = data.inputs.first().map_or(0, Vec::len);
    let train_x = &data.inputs[..config.train];
    let train_c = &data.classes[..config.train];

    let mut input_min = vec![f64::INFINITY; n_inputs];
    let mut input_max = vec![f64::NEG_INFINITY; n_inputs];
    for row in train_x {
        for i in 0..n_inputs {
            input_min[i] = input_min[i].min(row[i]);
            input_max[i] = input_max[i].max(row[i]);
        }
    }
    let input_range: Vec<f64> = (0..n_inputs)
        .map(|i| {
            if input_max[i] > input_min[i] {
                input_max[i] - input_min[i]
            } else {
                1.0
            }
        })
        .collect();
    let normalised: Vec<Vec<f64>> = train_x
        .iter()
        .map(|row| {
            (0..n_inputs)
                .map(|i| (row[i] - input_min[i]) / input_range[i])
                .collect()
        })
        .collect();

    let centres = kmeans(&normalised, config.centers, config.seed);
    let base_sigma = width(&centres);
    let mut model = RbfClassifier {
        n_inputs,
        n_classes,
        input_min,
        input_range,
        centres,
        sigma: base_sigma,
        weights: DMatrix::zeros(config.centers + 1, n_classes),
        train_accuracy: 0.0,
        validation_accuracy: 0.0,
        train_rows: config.train,
        validation_rows: config.validate,
    };

    // The width: the spread heuristic scaled by the factor that fits the
    // training rows best. With far fewer centres than rows and a ridge, a
    // narrow kernel cannot simply memorise them; validation rows stay unseen.
    let mut best = (f64::NEG_INFINITY, base_sigma);
    for factor in [0.5, 0.75, 1.0, 1.5, 2.0, 3.0] {
        model.sigma = base_sigma * factor;
        if model.fit(train_x, train_c).is_err() {
            continue;
        }
        let score = model.accuracy(train_x, train_c);
        if score > best.0 {
            best = (score, model.sigma);
        }
    }
    model.sigma = best.1;
    model.fit(train_x, train_c)?;

    model.train_accuracy = model.accuracy(train_x, train_c);
    let val = config.train..config.train + config.validate;
    model.validation_accuracy = model.accuracy(&data.inputs[val.clone()], &data.classes[val]);
    Ok(model)
}

/// Lloyd's k-means from a k-means++ start, fixed iterations, seeded.
fn kmeans(points: &[Vec<f64>], k: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let dist2 =
        |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum() };
    let mut centres: Vec<Vec<f64>> = vec![points[rng.random_range(0..points.len())].clone()];
    while centres.len() < k {
        let d: Vec<f64> = points
            .iter()
            .map(|p| {
                centres
                    .iter()
                    .map(|c| dist2(p, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let total: f64 = d.iter().sum();
        let pick = if total > 0.0 {
            let mut target = rng.random::<f64>() * total;
            let mut idx = d.len() - 1;
            for (i, di) in d.iter().enumerate() {
                if target < *di {
                    idx = i;
                    break;
                }
                target -= di;
            }
            idx
        } else {
            rng.random_range(0..points.len())
        };
        centres.push(points[pick].clone());
    }
    let dims = points[0].len();
    let mut assign = vec![0usize; points.len()];
    for _ in 0..50 {
        let mut changed = false;
        for (i, p) in points.iter().enumerate() {
            let mut best = 0;
            let mut best_d = f64::INFINITY;
            for (j, c) in centres.iter().enumerate() {
                let dd = dist2(p, c);
                if dd < best_d {
                    best_d = dd;
                    best = j;
                }
            }
            if assign[i] != best {
                assign[i] = best;
                changed = true;
            }
        }
        let mut sums = vec![vec![0.0; dims]; k];
        let mut counts = vec![0usize; k];
        for (p, &a) in points.iter().zip(&assign) {
            counts[a] += 1;
            for d in 0..dims {
                sums[a][d] += p[d];
            }
        }
        for j in 0..k {
            if counts[j] > 0 {
                centres[j] = sums[j].iter().map(|s| s / counts[j] as f64).collect();
            }
        }
        if !changed {
            break;
        }
    }
    centres
}

/// The usual spread heuristic: largest distance between centres over sqrt(2k).
fn width(centres: &[Vec<f64>]) -> f64 {
    let mut d_max: f64 = 0.0;
    for (i, a) in centres.iter().enumerate() {
        for b in &centres[i + 1..] {
            let d: f64 = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt();
            d_max = d_max.max(d);
        }
    }
    let res = d_max / (2.0 * centres.len() as f64).sqrt();
    if res > 0.0 {
        res
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datagen::{reachability_csv, ReachModel};

    #[test]
    fn trains_near_the_label_noise_ceiling_on_the_reach_data() {
        let text = reachability_csv(872, 1, &ReachModel::default());
        let data = parse_csv(&text, 5, 3).expect("generated data parses");
        let config = RbfConfig {
            centers: 40,
            train: 500,
            validate: 372,
            seed: 1,
        };
        let model = train(&data, 3, config).expect("trains");
        assert!(
            model.validation_accuracy > 0.8,
            "validation accuracy {}",
            model.validation_accuracy
        );
        assert!(
            model.validation_accuracy < 0.99,
            "label noise must keep it below 100%"
        );
        let again = train(&data, 3, config).expect("trains");
        assert_eq!(model.validation_accuracy, again.validation_accuracy);
    }

    #[test]
    fn absurd_sizes_are_errors_not_aborts() {
        let data = parse_csv("1,0\n2,1\n3,0\n", 1, 2).expect("parses");
        let config = RbfConfig {
            centers: 1,
            train: 2,
            validate: 1,
            seed: 1,
        };
        assert!(train(&data, 3_000_000_000, config).is_err());
        assert!(train(&data, 0, config).is_err());
        assert!(train(
            &data,
            2,
            RbfConfig {
                validate: usize::MAX,
                ..config
            }
        )
        .is_err());
        assert!(train(&data, 2, config).is_ok());
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let err = parse_csv("a,b,c\n1,2,0\n1,x,1\n", 2, 2).unwrap_err();
        assert_eq!((err.line, err.column), (3, 2));
        let err = parse_csv("1,2,5\n", 2, 3).unwrap_err();
        assert_eq!((err.line, err.column), (1, 3));
        let err = parse_csv("1,2\n", 2, 3).unwrap_err();
        assert_eq!(err.line, 1);
    }
}
