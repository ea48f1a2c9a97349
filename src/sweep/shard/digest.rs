//! The digest that identifies a sweep across its shards: a 64-bit FNV-1a hash of a canonical
//! serialization of what determines its numbers.
//!
//! It covers the validated problem's content (its TOML table as read, in file order, without
//! `[reference]`, which a sweep does not use; comments and layout do not count, the path does
//! not count), every sweep and pipeline setting, and the grid (keys, values, chunk length).
//! Two shards with the same digest were computed from the same numbers, so their points
//! belong to one sweep; a file edited between two shards, or run with other settings, gives
//! another digest and the merge refuses it.
//!
//! The serialization is the tool's own (type tags, lengths, IEEE bit patterns), not the TOML
//! or JSON writer's, so that it does not change with a dependency's formatting. An integer
//! and the float of the same value hash alike (`x = 1` is `x = 1.0` to the problem).

use crate::sweep::{Sweep, SweepSettings};

/// The version of the serialization below: a change of it makes old shards foreign.
const FORMAT: &str = "rigid-tmin sweep digest 1";

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn tag(&mut self, tag: u8) {
        self.bytes(&[tag]);
    }

    fn count(&mut self, n: usize) {
        self.bytes(&(n as u64).to_le_bytes());
    }

    fn text(&mut self, s: &str) {
        self.tag(b's');
        self.count(s.len());
        self.bytes(s.as_bytes());
    }

    fn number(&mut self, x: f64) {
        self.tag(b'f');
        self.bytes(&x.to_bits().to_le_bytes());
    }

    fn toml(&mut self, value: &toml::Value) {
        match value {
            toml::Value::String(s) => self.text(s),
            // Exactly representable integers hash as their float; larger ones as themselves.
            toml::Value::Integer(i) if i.unsigned_abs() <= 1 << 53 => self.number(*i as f64),
            toml::Value::Integer(i) => {
                self.tag(b'i');
                self.bytes(&i.to_le_bytes());
            }
            toml::Value::Float(x) => self.number(*x),
            toml::Value::Boolean(b) => self.tag(if *b { b'T' } else { b'F' }),
            toml::Value::Datetime(d) => {
                self.tag(b'd');
                self.text(&d.to_string());
            }
            toml::Value::Array(items) => {
                self.tag(b'a');
                self.count(items.len());
                items.iter().for_each(|v| self.toml(v));
            }
            toml::Value::Table(t) => self.table(t.iter()),
        }
    }

    fn table<'a>(&mut self, entries: impl Iterator<Item = (&'a String, &'a toml::Value)>) {
        let entries: Vec<_> = entries.collect();
        self.tag(b't');
        self.count(entries.len());
        for (key, value) in entries {
            self.text(key);
            self.toml(value);
        }
    }

    fn settings(&mut self, settings: &SweepSettings) {
        // Destructured without `..`: a new setting does not compile until it is hashed here.
        let SweepSettings {
            intervals,
            chunk,
            bisection_tolerance,
            bisection_steps,
            continuation_iterations,
            phase_shrink_limit,
            pipeline,
            rescue_starts,
        } = settings;
        for n in [
            *intervals,
            *chunk,
            *bisection_steps,
            *continuation_iterations,
            *rescue_starts,
        ] {
            self.count(n);
        }
        self.number(*bisection_tolerance);
        self.number(*phase_shrink_limit);
        // The pipeline settings as their JSON (shortest round-trip numbers: one text per
        // value); the normalization is not a file setting and is written by its Debug form.
        self.text(&serde_json::to_string(pipeline).unwrap_or_default());
        self.text(&format!("{:?}", pipeline.structure.normalization));
    }
}

/// The digest of `sweep`: 16 hexadecimal digits.
pub fn digest(sweep: &Sweep) -> String {
    let mut h = Fnv::new();
    h.text(FORMAT);
    h.table(
        sweep
            .table
            .iter()
            .filter(|(k, _)| k.as_str() != "reference"),
    );
    h.settings(&sweep.settings);
    h.count(sweep.grid.axes.len());
    for axis in &sweep.grid.axes {
        h.text(&axis.key.to_string());
        h.count(axis.values.len());
        axis.values.iter().for_each(|&v| h.number(v));
    }
    format!("{:016x}", h.0)
}

/// Whether `text` has the form of a digest.
pub fn is_digest(text: &str) -> bool {
    text.len() == 16 && text.bytes().all(|b| b.is_ascii_hexdigit())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::PipelineSettings;
    use crate::sweep::Axis;

    const FILE: &str = "name = \"di\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n\
        [controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1.0\nv = 1.0\n\
        [final]\nx = 0.0\nv = 0.0\n";

    fn of(path: &str, text: &str, vary: &str, change: impl Fn(&mut SweepSettings)) -> String {
        let mut settings = SweepSettings::new(20, PipelineSettings::default());
        change(&mut settings);
        let axes = vec![Axis::parse(vary).unwrap()];
        digest(&Sweep::new(path, text, axes, settings).unwrap())
    }

    #[test]
    fn the_digest_follows_the_numbers_not_the_path_or_the_layout() {
        let base = of("a.toml", FILE, "initial.x=1,2", |_| {});
        assert!(is_digest(&base), "{base}");
        // Another path, comments, `1` for `1.0`, a [reference]: the same sweep.
        let same = FILE.replace("x = 1.0", "x = 1 # start")
            + "[reference]\nsource = \"s\"\nfinal_time = \"3\"\n";
        assert_eq!(
            of("/elsewhere/b.toml", &same, "initial.x=1,2", |_| {}),
            base
        );
        // Any number of the problem, a setting, the grid: another sweep.
        let other = [
            of(
                "a.toml",
                &FILE.replace("v = 1.0", "v = 1.5"),
                "initial.x=1,2",
                |_| {},
            ),
            of(
                "a.toml",
                &FILE.replace("max = 1", "max = 2"),
                "initial.x=1,2",
                |_| {},
            ),
            of("a.toml", FILE, "initial.x=1,3", |_| {}),
            of("a.toml", FILE, "initial.v=1,2", |_| {}),
            of("a.toml", FILE, "initial.x=1,2", |s| s.chunk = 1),
            of("a.toml", FILE, "initial.x=1,2", |s| s.intervals = 30),
            of("a.toml", FILE, "initial.x=1,2", |s| {
                s.pipeline.direct.max_iterations += 1
            }),
            of("a.toml", FILE, "initial.x=1,2", |s| {
                s.bisection_tolerance = 1e-5
            }),
        ];
        for (k, d) in other.iter().enumerate() {
            assert_ne!(*d, base, "case {k}");
        }
        assert!(!is_digest("12345") && !is_digest("zzzzzzzzzzzzzzzz"));
    }
}
