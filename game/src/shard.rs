//! `game demo … --shard I/N`: one of N contiguous parts of a demo's frames, so that a batch
//! scheduler (a Kubernetes Indexed Job, a Slurm job array) can render a demo on N machines
//! into one folder. See docs/BATCH.md.
//!
//! The rule: the frames (the `--frames` range, else all) are cut into N contiguous runs in
//! order; each has `len / N` frames, and the first `len % N` one more. I is 0-based, like
//! `JOB_COMPLETION_INDEX`. Contiguous runs keep each machine's frames together (one GIF
//! segment, one progress bar, cheap to reason about); striding (frame `k` to shard `k % N`)
//! was rejected: it balances no better for a demo whose frames cost about the same, and it
//! scatters a failed shard's gap over the whole demo.

use std::ops::Range;

use anyhow::{Result, bail};

/// Environment variables that carry the shard index, in the order they are tried: a
/// Kubernetes Indexed Job's and a Slurm job array's.
pub const INDEX_VARIABLES: [&str; 2] = ["JOB_COMPLETION_INDEX", "SLURM_ARRAY_TASK_ID"];

/// Which shard to render: given, or read from the scheduler's environment when run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shard {
    /// `I/N`: shard I (0-based) of N.
    Index { index: u32, count: u32 },
    /// `auto/N`: the index comes from [`INDEX_VARIABLES`].
    Auto { count: u32 },
}

/// Parses `I/N` or `auto/N` (clap's value parser for `--shard`).
pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let (i, n) = s.split_once('/').ok_or_else(|| {
        format!("shard {s:?} must look like I/N (I from 0 to N-1) or auto/N, e.g. 0/4")
    })?;
    let count: u32 = n
        .trim()
        .parse()
        .map_err(|e| format!("shard {s:?}: the count {n:?} is not a whole number ({e})"))?;
    if count == 0 {
        return Err(format!("shard {s:?}: the count must be at least 1"));
    }
    if i.trim().eq_ignore_ascii_case("auto") {
        return Ok(Shard::Auto { count });
    }
    let index: u32 = i.trim().parse().map_err(|e| {
        format!("shard {s:?}: the index {i:?} is not a whole number or \"auto\" ({e})")
    })?;
    check_index(index, count).map_err(|e| format!("shard {s:?}: {e}"))?;
    Ok(Shard::Index { index, count })
}

fn check_index(index: u32, count: u32) -> Result<(), String> {
    if index >= count {
        return Err(format!(
            "the index {index} is not below the count {count}: shards are numbered 0 to {} \
             (0-based, like JOB_COMPLETION_INDEX)",
            count - 1
        ));
    }
    Ok(())
}

impl Shard {
    /// The shard's index and count; for `auto/N`, the index from `env` (a function so that
    /// tests need not set the process's environment). Says on stderr where the index came from.
    pub fn resolve(self, env: impl Fn(&str) -> Option<String>) -> Result<(u32, u32)> {
        let count = match self {
            Shard::Index { index, count } => return Ok((index, count)),
            Shard::Auto { count } => count,
        };
        let Some((name, value)) = INDEX_VARIABLES
            .iter()
            .find_map(|name| env(name).map(|value| (*name, value)))
        else {
            bail!(
                "--shard auto/{count}: neither {} is set; run under a Kubernetes Indexed Job or \
                 a Slurm job array, or give the index as --shard I/{count}",
                INDEX_VARIABLES.join(" nor ")
            );
        };
        let index: u32 = value.trim().parse().map_err(|e| {
            anyhow::anyhow!("--shard auto/{count}: {name}={value:?} is not a shard index ({e})")
        })?;
        if let Err(e) = check_index(index, count) {
            let hint = if name == "SLURM_ARRAY_TASK_ID" {
                format!("; submit the array as --array=0-{}", count - 1)
            } else {
                String::new()
            };
            bail!("--shard auto/{count}: {name}={index}: {e}{hint}");
        }
        eprintln!("shard {index} of {count} (0-based), the index from {name}");
        Ok((index, count))
    }
}

/// The `index`-th of `count` contiguous parts of `frames`: each `len / count` long, the first
/// `len % count` one longer. Parts may be empty when there are fewer frames than shards.
pub fn split(frames: Range<u32>, index: u32, count: u32) -> Range<u32> {
    assert!(index < count, "checked when the shard was parsed");
    let len = frames.end.saturating_sub(frames.start);
    let (base, extra) = (len / count, len % count);
    let start = frames.start + index * base + index.min(extra);
    let end = start + base + u32::from(index < extra);
    start..end
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_frame_once_in_order_and_differ_by_at_most_one() {
        for start in [0, 7] {
            for len in 0..=60 {
                for count in 1..=17 {
                    let frames = start..start + len;
                    let parts: Vec<_> = (0..count)
                        .map(|i| split(frames.clone(), i, count))
                        .collect();
                    let mut next = frames.start;
                    for part in &parts {
                        assert_eq!(part.start, next, "{frames:?} / {count}: {parts:?}");
                        assert!(part.end >= part.start);
                        next = part.end;
                    }
                    assert_eq!(next, frames.end, "{frames:?} / {count}: {parts:?}");
                    let lens: Vec<u32> = parts.iter().map(|p| p.len() as u32).collect();
                    let (min, max) = (lens.iter().min().unwrap(), lens.iter().max().unwrap());
                    assert!(max - min <= 1, "{frames:?} / {count}: {lens:?}");
                    // The longer parts come first.
                    assert!(lens.windows(2).all(|w| w[0] >= w[1]), "{lens:?}");
                }
            }
        }
    }

    #[test]
    fn the_first_len_mod_n_shards_get_the_extra_frame() {
        let parts: Vec<_> = (0..3).map(|i| split(10..17, i, 3)).collect();
        assert_eq!(parts, vec![10..13, 13..15, 15..17]);
        assert_eq!(
            split(0..2, 2, 3),
            2..2,
            "more shards than frames: the last is empty"
        );
    }

    #[test]
    fn shard_values_parse_or_say_why_not() {
        assert_eq!(parse_shard("0/4"), Ok(Shard::Index { index: 0, count: 4 }));
        assert_eq!(parse_shard("3/4"), Ok(Shard::Index { index: 3, count: 4 }));
        assert_eq!(parse_shard("auto/8"), Ok(Shard::Auto { count: 8 }));
        for (bad, needle) in [
            ("4/4", "not below the count 4"),
            ("0/0", "at least 1"),
            ("1", "must look like I/N"),
            ("-1/4", "not a whole number"),
            ("a/4", "not a whole number or \"auto\""),
            ("auto/x", "not a whole number"),
        ] {
            let e = parse_shard(bad).unwrap_err();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn auto_reads_the_kubernetes_index_then_the_slurm_one() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == name)
                    .map(|(_, v)| v.to_string())
            }
        };
        let auto = Shard::Auto { count: 4 };
        assert_eq!(
            auto.resolve(env(&[("JOB_COMPLETION_INDEX", "2")])).unwrap(),
            (2, 4)
        );
        assert_eq!(
            auto.resolve(env(&[("SLURM_ARRAY_TASK_ID", "3")])).unwrap(),
            (3, 4)
        );
        let both = env(&[("SLURM_ARRAY_TASK_ID", "3"), ("JOB_COMPLETION_INDEX", "1")]);
        assert_eq!(auto.resolve(both).unwrap(), (1, 4));
        for (pairs, needle) in [
            (
                &[][..],
                "neither JOB_COMPLETION_INDEX nor SLURM_ARRAY_TASK_ID is set",
            ),
            (
                &[("JOB_COMPLETION_INDEX", "two")][..],
                "JOB_COMPLETION_INDEX=\"two\" is not a shard index",
            ),
            (&[("SLURM_ARRAY_TASK_ID", "4")][..], "--array=0-3"),
        ] {
            let e = auto.resolve(env(pairs)).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
