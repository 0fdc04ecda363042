/* impactc: the start-up of the hello world on QEMU's MPS2 boards (mps2-an386, mps2-an500).
 *
 * The vector table, a reset handler that copies .data, zeroes .bss, turns the FPU on (before
 * any floating-point instruction) and starts the board's timer, then main over newlib's
 * semihosting (the output goes to QEMU's -semihosting console) and exit with main's code. A
 * fault ends the program through semihosting too, so that QEMU never hangs.
 *
 * The clock, impactc_mps2_ticks: the CMSDK APB timer 0 at 0x40000000, a 32-bit down counter
 * at the board's 25 MHz, accumulated into 64 bits (read at least every 171 s). Under
 * qemu-system-arm -icount shift=0 one instruction is one nanosecond of the board's time, so
 * that a solve's seconds times 1e9 are its instructions. */
#include <stdint.h>
#include <stdlib.h>

extern int main(void);
extern void initialise_monitor_handles(void);
extern uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end, __stack_top;

void impactc_mps2_reset(void);
unsigned long long impactc_mps2_ticks(void);
void _init(void);
void _fini(void);

/* what crti.o would give (-nostartfiles leaves it out): newlib's exit calls them */
void _init(void) {}
void _fini(void) {}

#define CPACR (*(volatile uint32_t*)0xE000ED88u)
#define TIMER0_CTRL (*(volatile uint32_t*)0x40000000u)
#define TIMER0_VALUE (*(volatile uint32_t*)0x40000004u)
#define TIMER0_RELOAD (*(volatile uint32_t*)0x40000008u)

static uint32_t timer_last;
static unsigned long long timer_total;

unsigned long long impactc_mps2_ticks(void) {
  uint32_t now = TIMER0_VALUE;
  timer_total += (uint32_t)(timer_last - now); /* it counts down, modulo 2^32 */
  timer_last = now;
  return timer_total;
}

/* semihosting SYS_EXIT with "run-time error": QEMU stops with a nonzero code */
static void impactc_mps2_fault(void) {
  register uint32_t reason __asm__("r0") = 0x18u;
  register uint32_t code __asm__("r1") = 0x20023u;
  __asm__ volatile("bkpt 0xab" : : "r"(reason), "r"(code) : "memory");
  for (;;) {
  }
}

void impactc_mps2_reset(void) {
  uint32_t* source = &__data_load;
  uint32_t* target = &__data_start;
  while (target < &__data_end) *target++ = *source++;
  for (target = &__bss_start; target < &__bss_end;) *target++ = 0;
  CPACR |= 0xFu << 20; /* CP10 and CP11: the FPU */
  __asm__ volatile("dsb\n\tisb" : : : "memory");
  TIMER0_RELOAD = 0xFFFFFFFFu;
  TIMER0_VALUE = 0xFFFFFFFFu;
  timer_last = 0xFFFFFFFFu;
  TIMER0_CTRL = 1u;
  initialise_monitor_handles();
  exit(main());
}

typedef void (*vector_t)(void);

__attribute__((section(".vectors"), used)) static const vector_t vectors[16] = {
  (vector_t)(uintptr_t)&__stack_top, impactc_mps2_reset,
  impactc_mps2_fault, impactc_mps2_fault, impactc_mps2_fault, impactc_mps2_fault,
  impactc_mps2_fault, 0, 0, 0, 0, impactc_mps2_fault, impactc_mps2_fault, 0,
  impactc_mps2_fault, impactc_mps2_fault};
