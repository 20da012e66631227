//! The RBF classifier model: trained at prepare time from CSV data (issue 4 fills this in).

use serde::Serialize;

#[derive(Clone, Debug, Default, Serialize)]
pub struct RbfClassifier {
    pub inputs: usize,
    pub classes: usize,
}
