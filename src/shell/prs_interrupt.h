/* prs_interrupt.h — what Ctrl-C does beyond stopping Lua: the place where
 * code that moves the machine hooks a safe stop.
 *
 * Ctrl-C is process-wide, so this registry is too (the one deliberate piece
 * of global state in prsh). prsh's SIGINT handler calls prs_interrupt_fire()
 * before it asks Lua to stop; that matters because a binding that blocks in C
 * (a move waiting for the drives) never runs the Lua hook. Two moments:
 *
 *  on_signal  runs inside the signal handler, immediately, on whatever thread
 *             took the signal. Async-signal-safe code only: atomic stores,
 *             write(2) of a prepared CAN frame (e.g. a CiA 402 quick stop),
 *             sem_post. No malloc, no printf, no locks, no Lua.
 *  on_return  runs on the main thread once the interrupted chunk has unwound
 *             (before the next prompt, or before a script exits with status
 *             1): anything is allowed there (log, disable drives, print).
 *
 * Usage by the rig (C side, e.g. in its Lua binding's constructor):
 *     static void stop_now(void *ctx)   { atomic_store(&((rig *)ctx)->halt, 1); }
 *     static void after_stop(void *ctx) { rig_disable((rig *)ctx); }
 *     r->intr = prs_interrupt_add(&(prs_interrupt_handler){stop_now, after_stop, r});
 *     ...and prs_interrupt_remove(r->intr) in its __gc/__close, before r is freed.
 * A wait loop in C can also poll prs_interrupt_count() and return an error
 * when it changes. Real-time threads should block SIGINT (pthread_sigmask)
 * so the handler runs on the main thread. Link target: prs_interrupt. */
#ifndef PRS_INTERRUPT_H
#define PRS_INTERRUPT_H

#define PRS_INTERRUPT_MAX 16

typedef struct {
  void (*on_signal)(void *ctx); /* async-signal-safe; may be NULL */
  void (*on_return)(void *ctx); /* main thread, after unwinding; may be NULL */
  void *ctx;
} prs_interrupt_handler;

/* Registers h (copied). Returns a handle >= 0, or -1 when all
 * PRS_INTERRUPT_MAX slots are taken or h has no callback. */
int prs_interrupt_add(const prs_interrupt_handler *h);
/* Unregisters; a handle of -1 or one already removed is ignored. */
void prs_interrupt_remove(int handle);
/* Signal side: calls every on_signal and counts the interrupt.
 * Async-signal-safe. */
void prs_interrupt_fire(void);
/* Interrupts fired since the program started. Async-signal-safe. */
unsigned long prs_interrupt_count(void);
/* Main-thread side: if any interrupt fired since the last call, calls every
 * on_return once and returns 1; otherwise returns 0. */
int prs_interrupt_settle(void);

/* Termination. SIGTERM (kill, systemd), SIGHUP (a closed terminal, a dropped
 * ssh session) and SIGQUIT end prsh, but never silently: the shell's handler
 * calls prs_interrupt_terminate(sig), which records why and fires the
 * registry exactly as Ctrl-C does (every on_signal at once: the quick
 * stop); Lua is then unwound in a way pcall cannot swallow, every on_return
 * runs (disable, write the log), the Lua state is closed (__gc of open
 * rigs) and prsh exits by the same signal. prs_interrupt_reason() tells an
 * on_return why it runs: 0 for Ctrl-C, else the signal number, or
 * PRS_INTERRUPT_EXIT for os.exit. Async-signal-safe. */
#define PRS_INTERRUPT_EXIT 256
/* the shell closing normally (end of input, the end of a script, a Lua
 * error): main() fires the registry with it before lua_close, because
 * lua_close finalizes in reverse order of creation and a run's log is
 * collected before the rig that should save it */
#define PRS_INTERRUPT_CLOSE 257
void prs_interrupt_terminate(int why);
int prs_interrupt_reason(void);
/* "SIGTERM", "SIGHUP", "SIGQUIT", "os.exit", "close", "Ctrl-C" (static strings). */
const char *prs_interrupt_reason_name(int why);

#endif
