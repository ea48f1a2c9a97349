//! Which shard this run is: `--shard I/N`, or a Slurm job array's task (its environment
//! variables), read and checked before anything is solved.

/// Why `--shard I/N` or the Slurm array variables do not name a shard (exit 2).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardChoiceError {
    /// Not of the form `I/N`.
    #[error("--shard {text}: expected I/N, e.g. 2/8")]
    Form {
        /// The argument.
        text: String,
    },
    /// `I` or `N` is not a whole number.
    #[error("--shard {text}: {part} is not a whole number")]
    NotWhole {
        /// The argument.
        text: String,
        /// `I` or `N`.
        part: &'static str,
    },
    /// `I` or `N` is a whole number beyond any count of shards.
    #[error(
        "--shard {text}: {part} is beyond any number of shards (at most {})",
        usize::MAX
    )]
    TooLarge {
        /// The argument.
        text: String,
        /// `I` or `N`.
        part: &'static str,
    },
    /// Not 1 ≤ I ≤ N.
    #[error("--shard {shard}/{shards}: need 1 ≤ I ≤ N")]
    Range {
        /// I.
        shard: usize,
        /// N.
        shards: usize,
    },
    /// A Slurm variable that is not a whole number.
    #[error("{name}={value} is not a whole number")]
    SlurmNotWhole {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// A Slurm variable that a job array always sets is missing.
    #[error("SLURM_ARRAY_TASK_ID is set but neither {name} nor SLURM_ARRAY_TASK_MAX is: not a Slurm job array's environment (give --shard I/N)")]
    SlurmMissing {
        /// The missing variable.
        name: &'static str,
    },
    /// The Slurm variables do not describe an array `MIN-MAX:STEP` holding the task.
    #[error("the Slurm array variables do not fit together: {reason}; give --shard I/N")]
    SlurmInconsistent {
        /// What does not fit.
        reason: String,
    },
}

/// Reads `i/n` (1 ≤ i ≤ n).
pub fn parse_shard(text: &str) -> Result<(usize, usize), ShardChoiceError> {
    let (i, n) = text.split_once('/').ok_or_else(|| ShardChoiceError::Form {
        text: text.to_string(),
    })?;
    let whole = |t: &str, part| {
        let t = t.trim();
        t.parse::<usize>().map_err(|e| {
            let (text, digits) = (text.to_string(), !t.is_empty());
            match e.kind() {
                std::num::IntErrorKind::PosOverflow if digits => {
                    ShardChoiceError::TooLarge { text, part }
                }
                _ => ShardChoiceError::NotWhole { text, part },
            }
        })
    };
    let (shard, shards) = (whole(i, "I")?, whole(n, "N")?);
    if shards == 0 || shard == 0 || shard > shards {
        return Err(ShardChoiceError::Range { shard, shards });
    }
    Ok((shard, shards))
}

/// The shard of a Slurm job array `--array=MIN-MAX:STEP`: task `SLURM_ARRAY_TASK_ID` is shard
/// `(ID - MIN) / STEP + 1` of `SLURM_ARRAY_TASK_COUNT` (so `--array=0-7`, `1-8` and `0-14:2`
/// all make 8 shards, and `5-9:2` maps tasks 5, 7, 9 to shards 1, 2, 3 of 3); without COUNT,
/// of the number of tasks from MIN to `SLURM_ARRAY_TASK_MAX` by STEP. MIN defaults to 0 and
/// STEP to 1. `None` outside a job array. Variables that do not fit together (an ID off the
/// array, a COUNT that is not the number of IDs from MIN to MAX by STEP, as for an array given
/// as a list) are refused rather than guessed at: a wrong guess would solve one shard twice
/// and another never.
pub fn shard_from_slurm(
    var: impl Fn(&str) -> Option<String>,
) -> Option<Result<(usize, usize), ShardChoiceError>> {
    let id = var("SLURM_ARRAY_TASK_ID")?;
    let number = |name: &'static str, value: Option<String>| {
        value
            .map(|v| {
                v.trim()
                    .parse::<usize>()
                    .map_err(|_| ShardChoiceError::SlurmNotWhole { name, value: v })
            })
            .transpose()
    };
    Some((|| {
        let get = |name: &'static str| number(name, var(name));
        let id = number("SLURM_ARRAY_TASK_ID", Some(id))?.unwrap_or(0);
        let count = get("SLURM_ARRAY_TASK_COUNT")?;
        let min = get("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let max = get("SLURM_ARRAY_TASK_MAX")?;
        let step = get("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
        slurm_shard(id, count, (min, max, step))
    })())
}

/// Shard `(id - min) / step + 1` of `count` (or of the array's tasks), when `id` is on the
/// array `min-max:step` and the array has `count` tasks.
fn slurm_shard(
    id: usize,
    count: Option<usize>,
    (min, max, step): (usize, Option<usize>, usize),
) -> Result<(usize, usize), ShardChoiceError> {
    let off = |reason: String| Err(ShardChoiceError::SlurmInconsistent { reason });
    if step == 0 {
        return off("SLURM_ARRAY_TASK_STEP=0".into());
    }
    let array = match max {
        Some(max) => format!("{min}-{max}:{step}"),
        None => format!("{min}-:{step}"),
    };
    let not_a_task = || format!("SLURM_ARRAY_TASK_ID={id} is not a task of the array {array}");
    let Some(from_min) = id.checked_sub(min).filter(|d| d % step == 0) else {
        return off(not_a_task());
    };
    let tasks = match max {
        Some(max) if id > max => return off(not_a_task()),
        Some(max) => Some((max - min) / step + 1),
        None => None,
    };
    let count = match (count, tasks) {
        (Some(count), Some(tasks)) if count != tasks => {
            return off(format!(
                "SLURM_ARRAY_TASK_COUNT={count}, but the array {array} has {tasks} tasks \
                 (an array given as a list of IDs cannot be mapped to shards)"
            ))
        }
        (Some(count), _) | (None, Some(count)) => count,
        (None, None) => {
            return Err(ShardChoiceError::SlurmMissing {
                name: "SLURM_ARRAY_TASK_COUNT",
            })
        }
    };
    let shard = from_min / step + 1;
    if shard > count {
        return off(format!(
            "SLURM_ARRAY_TASK_ID={id} is task {shard} of the array {array}, \
             but SLURM_ARRAY_TASK_COUNT={count}"
        ));
    }
    Ok((shard, count))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_is_i_of_n_in_whole_numbers() {
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        for bad in [
            "0/3",
            "4/3",
            "1/0",
            "a/2",
            "3",
            "1/-2",
            "1/99999999999999999999999",
        ] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        // Before: a number beyond usize was "not a whole number".
        let e = parse_shard("1/99999999999999999999999").unwrap_err();
        assert!(e.to_string().contains("beyond any number of shards"), "{e}");
    }

    /// The shard of a Slurm environment of `vars`.
    fn slurm(vars: &[(&str, &str)]) -> Option<Result<(usize, usize), ShardChoiceError>> {
        shard_from_slurm(|k| {
            vars.iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| v.to_string())
        })
    }

    const ID: &str = "SLURM_ARRAY_TASK_ID";
    const COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
    const MIN: &str = "SLURM_ARRAY_TASK_MIN";
    const MAX: &str = "SLURM_ARRAY_TASK_MAX";
    const STEP: &str = "SLURM_ARRAY_TASK_STEP";

    #[test]
    fn slurm_tasks_follow_the_arrays_min_and_step() {
        assert_eq!(
            slurm(&[(ID, "0"), (COUNT, "4"), (MIN, "0")]),
            Some(Ok((1, 4)))
        );
        assert_eq!(
            slurm(&[(ID, "4"), (COUNT, "4"), (MIN, "1")]),
            Some(Ok((4, 4)))
        );
        // --array=5-9:2: tasks 5, 7, 9 are shards 1, 2, 3 of 3.
        for (task, shard) in [("5", 1), ("7", 2), ("9", 3)] {
            let vars = [
                (ID, task),
                (COUNT, "3"),
                (MIN, "5"),
                (MAX, "9"),
                (STEP, "2"),
            ];
            assert_eq!(slurm(&vars), Some(Ok((shard, 3))), "task {task}");
        }
        // Without COUNT: the tasks from MIN to MAX by STEP.
        let vars = [(ID, "9"), (MIN, "5"), (MAX, "9"), (STEP, "2")];
        assert_eq!(slurm(&vars), Some(Ok((3, 3))));
        let refused: [&[(&str, &str)]; 7] = [
            &[
                (ID, "11"),
                (COUNT, "3"),
                (MIN, "5"),
                (MAX, "9"),
                (STEP, "2"),
            ],
            &[(ID, "9"), (COUNT, "4"), (MIN, "0")],
            &[(ID, "6"), (COUNT, "3"), (MIN, "5"), (MAX, "9"), (STEP, "2")],
            // --array=1,3,8: COUNT is not the tasks from MIN to MAX.
            &[(ID, "3"), (COUNT, "3"), (MIN, "1"), (MAX, "8"), (STEP, "1")],
            &[(ID, "1"), (COUNT, "3"), (MIN, "1"), (MAX, "3"), (STEP, "0")],
            &[(ID, "x"), (COUNT, "3")],
            &[(ID, "1")],
        ];
        for vars in refused {
            assert!(slurm(vars).unwrap().is_err(), "{vars:?}");
        }
        assert_eq!(shard_from_slurm(|_| None), None);
    }
}
