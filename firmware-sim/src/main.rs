//! The firmware: Cortex-M4F (`thumbv7em-none-eabihf`), blob in flash, one static arena,
//! results over semihosting. Built by `scripts/firmware` (feature `firmware`), run under
//! `qemu-system-arm -machine mps2-an386 -cpu cortex-m4`; the protocol is in
//! `mograph_firmware_sim::protocol`.
#![no_std]
#![no_main]

use core::fmt::{self, Write};
use core::panic::PanicInfo;
use core::ptr::{addr_of, addr_of_mut};
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::{syst::SystClkSource, DWT, SYST};
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};
use mograph_firmware_sim::golden::Query;
use mograph_firmware_sim::Clock;

// `GOLDEN`: the golden file's queries when built with MOGRAPH_FW_GOLDEN, else None.
include!(concat!(env!("OUT_DIR"), "/golden.rs"));

/// RAM budget, as in `memory.x`.
const RAM_BUDGET: usize = 256 * 1024;
/// RAM origin, as in `memory.x`.
const RAM_ORIGIN: usize = 0x2000_0000;
/// Stack paint pattern.
const PAINT: u32 = 0xDEAD_C0DE;
/// Arena bytes: the largest job's `arena_bytes` on the embedded blob (from `build.rs`).
const ARENA_BYTES: usize = parse(env!("MOGRAPH_FW_ARENA_BYTES"));

const fn parse(s: &str) -> usize {
    let b = s.as_bytes();
    let mut v = 0usize;
    let mut i = 0;
    while i < b.len() {
        v = v * 10 + (b[i] - b'0') as usize;
        i += 1;
    }
    v
}

#[repr(C, align(16))]
struct Aligned<T: ?Sized>(T);

/// The graph blob, in flash.
static BLOB: &Aligned<[u8]> = &Aligned(*include_bytes!(env!("MOGRAPH_FW_BLOB_PATH")));

/// The one arena every query runs in (zeroed `.bss`).
static mut ARENA: [u8; ARENA_BYTES] = [0; ARENA_BYTES];

extern "C" {
    static __sdata: u8;
    static __edata: u8;
    static __sbss: u8;
    static __ebss: u8;
    static __suninit: u8;
    static __euninit: u8;
    static __sheap: u8;
    static _stack_start: u8;
}

fn sym(s: *const u8) -> usize {
    s as usize
}

/// Semihosting stdout, one host call per line.
struct Out {
    host: Option<hio::HostStream>,
    buf: [u8; 256],
    len: usize,
}

impl Out {
    fn new() -> Self {
        Out {
            host: hio::hstdout().ok(),
            buf: [0; 256],
            len: 0,
        }
    }
    fn flush(&mut self) {
        if let Some(h) = self.host.as_mut() {
            let _ = h.write_all(self.buf.get(..self.len).unwrap_or(&[]));
        }
        self.len = 0;
    }
}

impl Write for Out {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            if self.len == self.buf.len() {
                self.flush();
            }
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
            if b == b'\n' {
                self.flush();
            }
        }
        Ok(())
    }
}

static WRAPS: AtomicU32 = AtomicU32::new(0);
const RELOAD: u32 = 0x00FF_FFFF;

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// SysTick on the core clock, extended to 64 bits by counting wraps.
struct SysTickClock;

impl Clock for SysTickClock {
    fn ticks(&mut self) -> u64 {
        loop {
            let w1 = WRAPS.load(Ordering::Relaxed);
            let v = SYST::get_current();
            let w2 = WRAPS.load(Ordering::Relaxed);
            if w1 == w2 {
                return w1 as u64 * (RELOAD as u64 + 1) + (RELOAD - v) as u64;
            }
        }
    }
}

/// `n` iterations of a two-instruction loop: 2n instructions, for calibrating ticks.
#[inline(never)]
fn spin(n: u32) {
    if n == 0 {
        return;
    }
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {0}, {0}, #1",
            "bne 2b",
            inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}

/// Fills the unused stack (from the end of the statics up to just below the current stack
/// pointer) with [`PAINT`].
#[inline(never)]
fn paint_stack() {
    let lo = sym(addr_of!(__sheap));
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = lo;
    while p + 64 < sp {
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack ever used: from the top down to the lowest word no longer painted.
fn stack_high_water() -> (usize, bool) {
    let lo = sym(addr_of!(__sheap));
    let top = sym(addr_of!(_stack_start));
    let mut p = lo;
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    // The lowest word overwritten means the stack reached the statics.
    (top - p, p == lo)
}

fn finish(out: &mut Out, ok: bool) -> ! {
    let _ = writeln!(out, "END {}", if ok { "ok" } else { "error" });
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::nop();
    }
}

#[entry]
fn main() -> ! {
    paint_stack();
    let mut out = Out::new();
    // Taken once, at boot: `None` would mean a second call.
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        finish(&mut out, false)
    };

    // DWT cycle counter: QEMU does not model it (reads stay 0), so probe before use.
    cp.DCB.enable_trace();
    DWT::unlock();
    cp.DWT.enable_cycle_counter();
    let c0 = DWT::cycle_count();
    spin(1000);
    let dwt_works = DWT::cycle_count() != c0;
    let _ = writeln!(
        out,
        "# DWT cycle counter {}",
        if dwt_works {
            "counts"
        } else {
            "does not count here"
        }
    );

    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(RELOAD);
    cp.SYST.clear_current();
    cp.SYST.enable_interrupt();
    cp.SYST.enable_counter();
    // Until the first reload the counter reads 0, which would look like a full period.
    while SYST::get_current() == 0 {}
    let mut clock = SysTickClock;
    // Calibration: under `-icount shift=0` QEMU's virtual clock advances 1 ns per
    // instruction, so ticks of this loop give instructions per tick.
    let t0 = clock.ticks();
    spin(1_000_000);
    let t1 = clock.ticks();
    let _ = writeln!(out, "CLOCK systick {} {}", 2_000_000u32, t1 - t0);

    let arena: &mut [u8] = unsafe { &mut *addr_of_mut!(ARENA) };
    // Hidden from the optimizer: with LTO it could otherwise fold checks of the constant
    // blob at compile time, and a flash image patched afterwards would go unchecked.
    let blob: &[u8] = core::hint::black_box(&BLOB.0);
    let result = match GOLDEN {
        Some(queries) => {
            mograph_firmware_sim::golden::run(blob, arena, queries, &mut out, &mut clock)
        }
        None => mograph_firmware_sim::run(blob, arena, &mut out, &mut clock),
    };

    let (hwm, overflow) = stack_high_water();
    let data = sym(addr_of!(__edata)) - sym(addr_of!(__sdata));
    let bss = sym(addr_of!(__ebss)) - sym(addr_of!(__sbss));
    let uninit = sym(addr_of!(__euninit)) - sym(addr_of!(__suninit));
    let statics = sym(addr_of!(__sheap)) - RAM_ORIGIN;
    let region = sym(addr_of!(_stack_start)) - sym(addr_of!(__sheap));
    let _ = writeln!(out, "STACK {hwm} {region}");
    let _ = writeln!(out, "STATIC {data} {bss} {uninit}");
    let _ = writeln!(out, "RAM {} {RAM_BUDGET}", statics + hwm);
    let fits = !overflow && statics + hwm <= RAM_BUDGET;
    if !fits {
        let _ = writeln!(out, "ERROR 303 ram stack reached the statics");
    }
    finish(&mut out, result.is_ok() && fits)
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    let mut out = Out::new();
    let _ = writeln!(out, "HARDFAULT pc=0x{:08x}", ef.pc());
    finish(&mut out, false)
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    let mut out = Out::new();
    let _ = writeln!(out, "PANIC {info}");
    finish(&mut out, false)
}
