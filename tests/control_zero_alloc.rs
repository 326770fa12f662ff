//! The controller's hot path with every plant option on (the laws, the quasi-steady deflection,
//! the gradient at an input vector, and the error where K_eff fails) allocates nothing, for n up
//! to 8 modes: a counting global allocator of this test binary's own, as in zero_alloc.rs, but on
//! the safe core directly (the FMU builds its design with `new` until it is wired to the options).

use flexarm_fmu::arm::{ArmMatrices, ArmParams, PhysicsOptions};
use flexarm_fmu::control::composite::{split_inputs, CompositeDesign, ControlParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static COUNT: Cell<Option<u64>> = const { Cell::new(None) };
}

fn note() {
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(Some(0)));
    f();
    COUNT.with(|c| c.replace(None)).unwrap()
}

#[test]
fn the_counter_sees_an_allocation() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
}

#[test]
fn laws_and_gradients_with_all_options_do_not_allocate() {
    let a = [1.42, 4.11, 7.2, 10.3, 13.4, 16.5, 19.6, 22.7];
    for n in [1, 2, 8] {
        // EI = 0.5 buckles upright under the payload's weight: the error path is exercised too.
        for ei in [60.0, 0.5] {
            let p = ArmParams {
                a: a[..n].to_vec(),
                ei,
                ..ArmParams::paper()
            };
            let options = PhysicsOptions {
                geometric_stiffening: true,
                zeta: vec![0.05; n],
                g: 9.81,
            };
            let d = CompositeDesign::with_options(
                &ArmMatrices::new(&p),
                &ControlParams::paper(),
                &options,
            )
            .unwrap();
            let mut x: Vec<f64> = (0..5 + 2 * n).map(|i| 0.01 * (i as f64).cos()).collect();
            x[3] = std::f64::consts::FRAC_PI_2;
            let (mut slow, mut fast) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let mut delta_bar = vec![0.0; n];
            let mut outcomes = (None, None);
            let count = allocations(|| {
                let (r, s) = split_inputs(&x, n);
                let t_bar = d.computed_torque(r, &s);
                let composite = d.composite(r, &s);
                let fast_t = d.fast_torque(t_bar, &s);
                let q = d.quasi_steady_deflection(t_bar, &s, &mut delta_bar);
                let g = d.torque_gradients(&x, &mut slow, &mut fast);
                outcomes = (
                    Some(composite.is_ok() && fast_t.is_ok()),
                    Some(q.is_ok() && g.is_ok()),
                );
                let _ = std::hint::black_box((t_bar, composite, fast_t));
            });
            assert_eq!(count, 0, "n = {n}, EI = {ei}");
            let fine = ei == 60.0;
            assert_eq!(outcomes, (Some(fine), Some(fine)), "n = {n}, EI = {ei}");
        }
    }
}
