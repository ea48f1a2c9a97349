//! Compiled evaluation tapes and Jacobian sparsity.
//!
//! A [`Tape`] evaluates a list of output expressions in one linear pass over the nodes they
//! reach, in ascending id order (a topological order of the DAG). Shared sub-expressions are
//! computed once; so when f and its Jacobian entries are compiled together, the Jacobian reuses
//! the intermediate values of f.

use super::graph::{real_pow, Func, Node};
use super::{Context, ExprId, SymbolId};
use std::collections::HashMap;

/// How a symbol gets its value when a tape runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TapeInput {
    /// From the input vector, at this position.
    Slot(usize),
    /// A fixed value (a parameter).
    Value(f64),
}

#[derive(Clone, Debug)]
enum Op {
    Input(usize),
    Const(f64),
    Sum { constant: f64, start: u32, end: u32 },
    Product { coef: f64, start: u32, end: u32 },
    Pow(u32, u32),
    Call(Func, u32),
    Atan2(u32, u32),
}

/// A compiled list of expressions; see the module documentation.
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    operands: Vec<(u32, f64)>,
    outputs: Vec<u32>,
    n_inputs: usize,
}

/// Structural non-zeros of `∂f/∂v`, row-major, with their expressions.
#[derive(Clone, Debug, Default)]
pub struct SparseJacobian {
    /// Row (output index) of each entry.
    pub rows: Vec<usize>,
    /// Column (variable index) of each entry.
    pub cols: Vec<usize>,
    /// The derivative expression of each entry.
    pub entries: Vec<ExprId>,
}

impl Context {
    /// `∂fᵢ/∂vⱼ` for every structurally non-zero pair.
    pub fn jacobian(&mut self, f: &[ExprId], vars: &[SymbolId]) -> SparseJacobian {
        let mut jac = SparseJacobian::default();
        for (i, &fi) in f.iter().enumerate() {
            let free = self.free_symbols(fi);
            for (j, &v) in vars.iter().enumerate() {
                if !free.contains(&v) {
                    continue;
                }
                let d = self.derivative(fi, v);
                if !self.is_zero(d) {
                    jac.rows.push(i);
                    jac.cols.push(j);
                    jac.entries.push(d);
                }
            }
        }
        jac
    }

    /// Compiles `outputs` into a tape; `bind` says where each symbol's value comes from.
    /// Returns the first unbound symbol as the error.
    pub fn compile(
        &self,
        outputs: &[ExprId],
        n_inputs: usize,
        bind: &dyn Fn(SymbolId) -> Option<TapeInput>,
    ) -> Result<Tape, SymbolId> {
        let mut reached: Vec<ExprId> = Vec::new();
        let mut seen: HashMap<ExprId, ()> = HashMap::new();
        let mut stack: Vec<ExprId> = outputs.to_vec();
        while let Some(e) = stack.pop() {
            if seen.insert(e, ()).is_some() {
                continue;
            }
            reached.push(e);
            stack.extend(self.children(e));
        }
        reached.sort();
        let slot: HashMap<ExprId, u32> = reached
            .iter()
            .enumerate()
            .map(|(i, &e)| (e, i as u32))
            .collect();
        let mut ops = Vec::with_capacity(reached.len());
        let mut operands = Vec::new();
        for &e in &reached {
            let op = match self.node(e) {
                Node::Num(v) => Op::Const(v.get()),
                Node::Sym(s) => match bind(*s) {
                    Some(TapeInput::Slot(k)) => Op::Input(k),
                    Some(TapeInput::Value(v)) => Op::Const(v),
                    None => return Err(*s),
                },
                Node::Sum { constant, terms } => {
                    let start = operands.len() as u32;
                    operands.extend(terms.iter().map(|&(t, c)| (slot[&t], c.get())));
                    Op::Sum {
                        constant: constant.get(),
                        start,
                        end: operands.len() as u32,
                    }
                }
                Node::Product { coef, factors } => {
                    let start = operands.len() as u32;
                    operands.extend(factors.iter().map(|&(b, k)| (slot[&b], k.get())));
                    Op::Product {
                        coef: coef.get(),
                        start,
                        end: operands.len() as u32,
                    }
                }
                Node::Pow(a, b) => Op::Pow(slot[a], slot[b]),
                Node::Call(f, a) => Op::Call(*f, slot[a]),
                Node::Atan2(y, x) => Op::Atan2(slot[y], slot[x]),
            };
            ops.push(op);
        }
        Ok(Tape {
            ops,
            operands,
            outputs: outputs.iter().map(|e| slot[e]).collect(),
            n_inputs,
        })
    }
}

impl Tape {
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Length of the input vector the tape expects.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// Number of operations (one per distinct node reached).
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// True when the tape has no operations.
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// Scratch space the tape needs, to allocate once and reuse.
    pub fn workspace(&self) -> Vec<f64> {
        vec![0.0; self.ops.len()]
    }

    /// Evaluates every output: `out[i]` receives output `i`. `work` comes from
    /// [`Tape::workspace`]; `inputs` has [`Tape::n_inputs`] values.
    pub fn evaluate(&self, inputs: &[f64], work: &mut [f64], out: &mut [f64]) {
        for (i, op) in self.ops.iter().enumerate() {
            let v = match *op {
                Op::Input(k) => inputs[k],
                Op::Const(c) => c,
                Op::Sum {
                    constant,
                    start,
                    end,
                } => {
                    let mut acc = constant;
                    for &(s, c) in &self.operands[start as usize..end as usize] {
                        acc += c * work[s as usize];
                    }
                    acc
                }
                Op::Product { coef, start, end } => {
                    let mut acc = coef;
                    for &(s, k) in &self.operands[start as usize..end as usize] {
                        acc *= real_pow(work[s as usize], k);
                    }
                    acc
                }
                Op::Pow(a, b) => work[a as usize].powf(work[b as usize]),
                Op::Call(f, a) => f.apply(work[a as usize]),
                Op::Atan2(y, x) => work[y as usize].atan2(work[x as usize]),
            };
            work[i] = v;
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = work[s as usize];
        }
    }

    /// Convenience: evaluates into a fresh vector (allocates; not for hot loops).
    pub fn evaluate_to_vec(&self, inputs: &[f64]) -> Vec<f64> {
        let mut work = self.workspace();
        let mut out = vec![0.0; self.outputs.len()];
        self.evaluate(inputs, &mut work, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tape_matches_tree_and_shares_work() {
        let mut c = Context::new();
        let f = c
            .parse_expression("q1*p2^2/(1 + q1^2)^2 + sin(q1)*exp(p2)")
            .unwrap();
        let q1 = c.symbol_id("q1").unwrap();
        let p2 = c.symbol_id("p2").unwrap();
        let jac = c.jacobian(&[f], &[q1, p2]);
        assert_eq!(jac.cols, vec![0, 1]);
        let mut outs = vec![f];
        outs.extend(&jac.entries);
        let tape = c
            .compile(&outs, 2, &|s| {
                Some(TapeInput::Slot(if s == q1 { 0 } else { 1 }))
            })
            .unwrap();
        let x = [0.7, -1.3];
        let got = tape.evaluate_to_vec(&x);
        for (k, &e) in outs.iter().enumerate() {
            let want = c.evaluate(e, &|s| if s == q1 { x[0] } else { x[1] });
            assert!((got[k] - want).abs() <= 1e-14 * want.abs().max(1.0));
        }
        let single = c
            .compile(&[f], 2, &|s| {
                Some(TapeInput::Slot(if s == q1 { 0 } else { 1 }))
            })
            .unwrap();
        assert!(
            tape.len() < single.len() * 4,
            "Jacobian should share f's nodes"
        );
    }

    #[test]
    fn unbound_symbol_is_reported() {
        let mut c = Context::new();
        let f = c.parse_expression("x + y").unwrap();
        let x = c.symbol_id("x").unwrap();
        let y = c.symbol_id("y").unwrap();
        let err = c
            .compile(&[f], 1, &|s| (s == x).then_some(TapeInput::Slot(0)))
            .unwrap_err();
        assert_eq!(err, y);
    }
}
