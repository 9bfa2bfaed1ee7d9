//! Exports for other tools: the product with its accepting states labelled, for Storm.

use lcmdp::Lcmdp;

use crate::{Error, Plan, Stage};

fn internal(e: lcmdp::Error) -> Error {
    Error::Internal { stage: Stage::Product, message: e.to_string() }
}

impl Plan {
    /// The product model with one extra proposition per spec, `accepting_<name>`, on the states accepting for
    /// that spec: what `--export-product` writes as DRN, so that Storm can check the LP on the very same product.
    pub fn product_for_export(&self) -> Result<Lcmdp, Error> {
        let o = self;
        let model = o.product.model();
        let labels = model.labels();
        let specs = &o.experiment.specs;
        let mut props = labels.props().to_vec();
        let first_acc = props.len();
        props.extend(specs.iter().map(|s| format!("accepting_{}", s.name)));
        let mut per_state: Vec<Vec<lcmdp::PropId>> = Vec::with_capacity(model.num_states());
        for x in 0..model.num_states() {
            let mut set = labels.symbols()[labels.symbol(lcmdp::StateId::new(x)).as_usize()].clone();
            for j in 0..specs.len() {
                if o.product.accepting(j)[x] {
                    set.push(lcmdp::PropId::new(first_acc + j));
                }
            }
            per_state.push(set);
        }
        // Intern the sets as symbols.
        let mut symbols: Vec<Vec<lcmdp::PropId>> = Vec::new();
        let mut index = std::collections::HashMap::new();
        let state_symbol = per_state
            .into_iter()
            .map(|set| {
                *index.entry(set.clone()).or_insert_with(|| {
                    symbols.push(set);
                    lcmdp::SymbolId::new(symbols.len() - 1)
                })
            })
            .collect();
        let labels = lcmdp::Labels::from_parts(props, symbols, state_symbol).map_err(internal)?;
        let mut parts = model.clone().into_parts();
        parts.labels = Some(labels);
        Lcmdp::from_parts_unvalidated(parts).map_err(internal)
    }
}
