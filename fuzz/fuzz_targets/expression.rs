//! The expression parser, derivation and tape evaluation: any text as an expression in
//! `x, y, u` must parse or fail cleanly; a parsed one is differentiated in each symbol, printed
//! and parsed back to the same node, and evaluated by the tree walker and by a compiled tape,
//! which must agree.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigid_tmin::expr::{Context, TapeInput};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut c = Context::new();
    for n in ["x", "y", "u"] {
        c.symbol(n);
    }
    let Ok(f) = c.parse_expression(text) else {
        return;
    };
    let syms: Vec<_> = ["x", "y", "u"]
        .iter()
        .map(|n| c.symbol_id(n).unwrap())
        .collect();
    let mut outputs = vec![f];
    for &s in &syms {
        outputs.push(c.derivative(f, s));
    }
    for &e in &outputs {
        let printed = c.display(e);
        let again = c
            .parse_expression(&printed)
            .expect("a printed expression parses");
        assert_eq!(again, e, "`{printed}` parses back as another node");
    }
    let point = [0.3, -1.7, 0.9];
    let value = |s| point[syms.iter().position(|&t| t == s).unwrap_or(0)];
    let tree: Vec<f64> = outputs.iter().map(|&e| c.evaluate(e, &value)).collect();
    let bind = |s| syms.iter().position(|&t| t == s).map(TapeInput::Slot);
    if let Ok(tape) = c.compile(&outputs, syms.len(), &bind) {
        let out = tape.evaluate_to_vec(&point);
        for (a, b) in tree.iter().zip(&out) {
            let same =
                (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 1e-12 * (1.0 + a.abs());
            assert!(same, "tree {a} and tape {b} differ for `{text}`");
        }
    }
});
