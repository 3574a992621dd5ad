//! Margins recorded four robots at a time, from a lane group's full outputs in lanes: the
//! same records as [`super::observe`] takes robot by robot, held in lanes between the steps
//! and written into the margins when they are read.

use super::closed_loop::Scratch;
use super::layout::Check;
use super::observe::{Extreme, Margin, record};
use crate::rt::{Lanes, Scalar};
use wide::CmpLt;

/// One check of one lane group's robots, lane by lane (the unused lanes repeat the last
/// robot): a margin's record while it is taken in lanes.
#[derive(Clone, Copy, Debug)]
struct Slot {
    /// The tightest distance so far ([`Margin::tightest`]).
    tight: Lanes,
    /// Its time, seconds (NaN: nothing recorded yet).
    t: Lanes,
    /// Its size relative to the interval's width ([`Margin::relative`]).
    relative: Lanes,
    /// Every bit set where the signal has been kept ([`Margin::kept`]).
    kept: Lanes,
}

/// Every lane group's margins in lanes.
#[derive(Clone, Debug, Default)]
pub(super) struct LaneMargins {
    /// Each lane group's robots, in the order of its lanes.
    robots: Vec<Vec<usize>>,
    /// Group by group, check by check: the records, ahead of the margins when `ahead`.
    slots: Vec<Slot>,
    /// Group by group, check by check: the largest |value| after the transient recorded
    /// in lanes, lane by lane (−∞: none), folded into the margins when they are read.
    tops: Vec<Lanes>,
    /// Whether `slots` hold the latest records (the margins' are behind them).
    ahead: bool,
}

/// All bits set where `b`.
fn mask(b: bool) -> f64 {
    if b { f64::from_bits(u64::MAX) } else { 0.0 }
}

impl LaneMargins {
    /// Records at `t` the `checks` of every lane group's robots (`margins`: each robot's
    /// checks in a row) from the full outputs in lanes of `s`, all finite: in lanes where
    /// the distance is positive or the signal is no longer kept, robot by robot into the
    /// margins where a record is the first or breaks a margin.
    pub(super) fn record(
        &mut self,
        margins: &mut [Margin],
        checks: &[Check],
        s: &Scratch,
        (t, after): (f64, bool),
    ) {
        let nc = checks.len();
        if self.robots.is_empty() {
            self.robots = s.lane_rows().map(|(r, _)| r.to_vec()).collect();
            self.tops = vec![Lanes::splat(f64::NEG_INFINITY); self.robots.len() * nc];
        }
        if !self.ahead {
            self.slots = (0..self.robots.len() * nc)
                .map(|at| load(margins, &self.robots[at / nc], nc, at % nc))
                .collect();
            self.ahead = true;
        }
        for (h, (robots, out)) in s.lane_rows().enumerate() {
            for (k, c) in checks.iter().enumerate() {
                let (v, lo, hi) = (out[c.value], out[c.lo], out[c.hi]);
                let at = h * nc + k;
                if after {
                    self.tops[at] = Scalar::max(self.tops[at], Scalar::abs(v));
                }
                let d = Scalar::min(v - lo, hi - v);
                let slot = &mut self.slots[at];
                let breaks = slot.kept & !c.keeps_lanes(v, lo, hi);
                if (slot.t.is_nan() | d.is_nan() | breaks).any() {
                    store(slot, margins, robots, nc, k);
                    for (i, &r) in robots.iter().enumerate() {
                        let [v, lo, hi] = [v, lo, hi].map(|x| x.as_array_ref()[i]);
                        record(
                            &mut margins[r * nc + k],
                            c.keeps(v, lo, hi),
                            (v, lo, hi),
                            t,
                            false,
                        );
                    }
                    *slot = load(margins, robots, nc, k);
                    continue;
                }
                let tighter = d.cmp_lt(slot.tight);
                slot.tight = tighter.blend(d, slot.tight);
                slot.t = tighter.blend(Lanes::splat(t), slot.t);
                slot.relative = tighter.blend(d / (hi - lo), slot.relative);
            }
        }
    }

    /// Checks per robot.
    fn checks(&self) -> usize {
        self.tops.len() / self.robots.len().max(1)
    }

    /// Every slot into `margins`, when the slots are ahead of them.
    fn store_ahead(&self, margins: &mut [Margin]) {
        let nc = self.checks();
        if self.ahead {
            for (at, slot) in self.slots.iter().enumerate() {
                store(slot, margins, &self.robots[at / nc], nc, at % nc);
            }
        }
    }

    /// Writes the records in lanes into `margins`, with the largest |values| folded in.
    pub(super) fn write(&self, margins: &mut [Margin]) {
        self.store_ahead(margins);
        let nc = self.checks();
        for (at, top) in self.tops.iter().enumerate() {
            for (&r, &top) in self.robots[at / nc].iter().zip(top.as_array_ref()) {
                let m = &mut margins[r * nc + at % nc];
                if top > f64::NEG_INFINITY {
                    let a = m.max_abs_after_transient.map_or(top, |a| a.max(top));
                    m.max_abs_after_transient = Some(a);
                }
            }
        }
    }

    /// Writes the records in lanes into `margins`, which are then ahead (the largest
    /// |values| stay in lanes: they are folded in by [`LaneMargins::write`]).
    pub(super) fn sync(&mut self, margins: &mut [Margin]) {
        self.store_ahead(margins);
        self.ahead = false;
    }
}

/// Check `k` of the lanes' `robots` (`nc` checks per robot) from their margins, the unused
/// lanes the last robot's.
fn load(margins: &[Margin], robots: &[usize], nc: usize, k: usize) -> Slot {
    let m = |i: usize| &margins[robots[i.min(robots.len() - 1)] * nc + k];
    let lanes = |f: &dyn Fn(&Margin) -> f64| Lanes::new(std::array::from_fn(|i| f(m(i))));
    Slot {
        tight: lanes(&|m| m.tightest.value),
        t: lanes(&|m| m.tightest.t),
        relative: lanes(&|m| m.relative),
        kept: lanes(&|m| mask(m.kept)),
    }
}

/// `slot` (check `k` of the lanes' `robots`) into their margins.
fn store(slot: &Slot, margins: &mut [Margin], robots: &[usize], nc: usize, k: usize) {
    for (i, &r) in robots.iter().enumerate() {
        let m = &mut margins[r * nc + k];
        let lane = |x: Lanes| x.as_array_ref()[i];
        m.tightest = Extreme {
            value: lane(slot.tight),
            t: lane(slot.t),
            robot: m.robot,
        };
        m.relative = lane(slot.relative);
        m.kept = lane(slot.kept).to_bits() != 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn margin(robot: u32) -> Margin {
        Margin {
            signal: "s".into(),
            kind: "bound",
            robot,
            kept: true,
            tightest: Extreme {
                value: f64::INFINITY,
                t: f64::NAN,
                robot,
            },
            relative: f64::NAN,
            max_abs_after_transient: None,
        }
    }

    /// A slot loaded from margins and stored back leaves them as they were, the unused
    /// lanes those of the last robot.
    #[test]
    fn a_slot_stores_what_it_loaded() {
        let mut margins: Vec<Margin> = (1..=3).map(margin).collect();
        margins[1].kept = false;
        margins[1].tightest = Extreme {
            value: -0.5,
            t: 2.0,
            robot: 2,
        };
        margins[1].relative = -0.25;
        let before = format!("{margins:?}");
        let slot = load(&margins, &[2, 1], 1, 0);
        assert_eq!(
            slot.kept.as_array_ref().map(f64::to_bits),
            [u64::MAX, 0, 0, 0]
        );
        store(&slot, &mut margins, &[2, 1], 1, 0);
        assert_eq!(format!("{margins:?}"), before);
    }

    /// Scratch holding the full outputs in lanes of one partial group of three robots:
    /// per robot, two checks of three outputs each (value, lower end, upper end).
    fn scratch(rows: &[[f64; 6]; 3]) -> Scratch {
        let lane = |k: usize| Lanes::new(std::array::from_fn(|i| rows[i.min(2)][k]));
        let mut s = Scratch::default();
        s.full = rows.iter().map(|r| r.to_vec()).collect();
        s.full_lanes = (0..6).map(lane).collect();
        s.lane_robots = vec![vec![0, 1, 2]];
        s
    }

    /// Over 400 records of draws that tighten, tie, break and recover, before and after the
    /// transient, some taken from the rows in between, the margins recorded in lanes are
    /// the margins recorded robot by robot, to the bit, whenever they are read.
    #[test]
    fn margins_recorded_in_lanes_are_those_recorded_robot_by_robot() {
        // One check with open ends, one with closed ends (a tie at an end keeps it).
        let checks = [0, 3].map(|at| Check {
            name: format!("c{at}"),
            value: at,
            lo: at + 1,
            hi: at + 2,
            lo_open: at == 0,
            hi_open: at == 0,
        });
        let start: Vec<Margin> = (0..6).map(|k| margin(k / 2 + 1)).collect();
        let (mut want, mut got) = (start.clone(), start);
        let mut lanes = LaneMargins::default();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut draw = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut last = [[0.0; 6]; 3];
        for step in 0..400 {
            let t = 0.01 * f64::from(step);
            let mut rows = [[0.0; 6]; 3];
            for (r, row) in rows.iter_mut().enumerate() {
                for k in [0, 3] {
                    // Inside (0, 1) on a narrowing range, now and then the last value, and
                    // for the first robot's first check now and then outside.
                    row[k] = match draw() {
                        u if u < 0.1 => last[r][k],
                        u if u < 0.12 && r + k == 0 => 1.5 * draw() - 0.25,
                        _ => 0.05 + 0.9 * draw() * (1.0 - t / 5.0).max(0.1),
                    };
                    (row[k + 1], row[k + 2]) = (0.0, 1.0);
                }
            }
            last = rows;
            let (s, after) = (scratch(&rows), t >= 2.0);
            for (r, row) in rows.iter().enumerate() {
                for (k, c) in checks.iter().enumerate() {
                    let (v, lo, hi) = c.values_in(row);
                    record(
                        &mut want[r * 2 + k],
                        c.keeps(v, lo, hi),
                        (v, lo, hi),
                        t,
                        after,
                    );
                }
            }
            if step % 37 == 36 {
                // A step recorded from the rows.
                lanes.sync(&mut got);
                for (r, row) in rows.iter().enumerate() {
                    for (k, c) in checks.iter().enumerate() {
                        let (v, lo, hi) = c.values_in(row);
                        record(
                            &mut got[r * 2 + k],
                            c.keeps(v, lo, hi),
                            (v, lo, hi),
                            t,
                            after,
                        );
                    }
                }
            } else {
                lanes.record(&mut got, &checks, &s, (t, after));
            }
            let mut read = got.clone();
            lanes.write(&mut read);
            assert_eq!(format!("{read:?}"), format!("{want:?}"), "step {step}");
        }
        assert!(want.iter().any(|m| !m.kept) && want.iter().any(|m| m.kept));
    }
}
