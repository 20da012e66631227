//! Models at check time: their data is read through the loader and they are
//! trained, so a missing file or a failed training is reported where the model is declared.

use super::limits::{MAX_TRAIN_ROWS, MAX_TRAIN_WORK};
use super::resolve::{Checker, ItemRef};
use crate::diag::{Code, Diagnostic};
use crate::source::Loader;
use crate::syntax::ast;

impl<'f> Checker<'f> {
    /// Every `model` item, in `ModelId` order.
    pub(super) fn model_items(&self) -> Vec<ItemRef> {
        let mut items: Vec<ItemRef> = self
            .all_items()
            .into_iter()
            .filter(|(_, i)| matches!(i, ast::Item::Model(_)))
            .map(|(r, _)| r)
            .collect();
        items.sort_by_key(|r| self.model_ids[r]);
        items
    }

    /// Reads each model's data through the loader, so a missing or malformed
    /// file is reported at check time, where the model is declared.
    pub(super) fn check_model_data(&mut self, loader: &dyn Loader) {
        for r in self.model_items() {
            let sig = &self.models[self.model_ids[&r].0 as usize];
            let (Some((path, span)), inputs, classes, false) =
                (sig.data.clone(), sig.inputs, sig.classes, sig.oversized)
            else {
                continue;
            };
            let d = match loader.load(&self.files[r.file].name, &path) {
                Err(why) => {
                    Diagnostic::new(Code::BadModel, format!("cannot read model data `{path}`"))
                        .at(span, "looked for this file beside the model's file")
                        .with_note(why)
                }
                // Sizes already reported as wrong make every row look wrong; skip the rows then.
                Ok(_) if inputs == 0 || classes == 0 => continue,
                Ok((name, text)) => {
                    match crate::rbf::parse_csv(&text, inputs as usize, classes as usize) {
                        Ok(data) => match self.train_model(r, &name, &data) {
                            Ok(()) => continue,
                            Err(d) => d,
                        },
                        Err(e) => Diagnostic::new(
                            Code::BadModel,
                            format!(
                                "model data `{name}`, line {}, column {}: {}",
                                e.line, e.column, e.message
                            ),
                        )
                        .at(
                            span,
                            format!("rows of {inputs} inputs and a class below {classes}"),
                        ),
                    }
                }
            };
            self.report(d);
        }
    }

    /// Trains model `r` on its parsed data (defaults: every row not
    /// validating trains, 40 centres at most, seed 1), keeping the result in its signature.
    fn train_model(
        &mut self,
        r: ItemRef,
        file: &str,
        data: &crate::rbf::Dataset,
    ) -> Result<(), Diagnostic> {
        let sig = &self.models[self.model_ids[&r].0 as usize];
        let rows = data.inputs.len();
        let validate = sig.validate.map_or(0, |v| v as usize);
        let train = sig
            .train
            .map_or(rows.saturating_sub(validate), |v| v as usize);
        let config = crate::rbf::RbfConfig {
            centers: sig.centers.map_or(train.min(40), |v| v as usize),
            train,
            validate,
            seed: sig.seed.unwrap_or(1),
        };
        // The arguments are bounded already; the rows the data gives are not.
        let work = (train as u64).saturating_mul((config.centers as u64).pow(2));
        if train > MAX_TRAIN_ROWS as usize || work > MAX_TRAIN_WORK {
            return Err(Diagnostic::new(
                Code::BadModel,
                format!(
                    "model `{}` would train on {train} rows with {} centres, too many to train at check time",
                    sig.name, config.centers
                ),
            )
            .at(sig.span, "this model")
            .with_note(format!(
                "training runs on every check and costs about rows × centres²; at most {MAX_TRAIN_ROWS} rows and {MAX_TRAIN_WORK} for rows × centres²"
            ))
            .with_help("give `train: N` to use fewer rows, or fewer `centers`"));
        }
        match crate::rbf::train(data, sig.classes as usize, config) {
            Ok(model) => {
                let id = self.model_ids[&r].0 as usize;
                self.models[id].trained = Some(model);
                Ok(())
            }
            Err(why) => Err(Diagnostic::new(
                Code::BadModel,
                format!("model `{}` cannot be trained on `{file}`: {why}", sig.name),
            )
            .at(sig.span, "this model")
            .with_help("check `centers`, `train` and `validate` against the rows of the data")),
        }
    }
}
