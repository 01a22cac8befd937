/* prs_error.h — the one error type of every C layer of prsh.
 *
 * An error keeps three things across layers: a code (what kind of failure,
 * one space for every layer, so a CAN timeout is still a timeout when the
 * rig reports it and "out of memory" is never turned into "bad argument"),
 * the domain that raised it (core, sim, can, rig, io), and a message.
 *
 * The rule for messages: C says what failed and the value, without naming
 * its own function ("mass matrix singular at s = ..."). A layer that adds
 * context prepends it once with prs_error_wrap ("axis 2 (node 2): ...");
 * the Lua binding adds the Lua function's name once ("rig:enable: ...").
 * Nobody strips or guesses prefixes.
 *
 * Operations that can stop for a reason also hand the code out
 * machine-readably: prs_status_name() is the stable word ("timeout",
 * "abort", ...) that Lua returns as the third value of nil, msg, code. */
#ifndef PRS_ERROR_H
#define PRS_ERROR_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  PRS_OK = 0,
  PRS_EINVAL,       /* bad argument, parameter or text (NaN, out of range, malformed) */
  PRS_EUNREACHABLE, /* pose outside the workspace (IK has no real root) */
  PRS_ENOCONV,      /* an iteration (direct kinematics, ...) did not converge */
  PRS_ESINGULAR,    /* a Jacobian or matrix is singular at this configuration */
  PRS_ENOMEM,       /* out of memory */
  PRS_ELIMIT,       /* a documented size or work limit was exceeded */
  PRS_EIO,          /* a system call or file operation failed (errno in detail) */
  PRS_ENODEV,       /* interface or device missing (no AF_CAN, no such bus) */
  PRS_EAGAIN,       /* would block (TX queue full) */
  PRS_ETIMEOUT,     /* a peer did not answer in time */
  PRS_EABORT,       /* SDO aborted by the peer (abort code in detail) */
  PRS_EPROTO,       /* a peer broke the protocol */
  PRS_ESTATE,       /* a device or object in a state that refuses the request */
  PRS_EBUSOFF,      /* CAN controller bus-off */
  PRS_EINTR,        /* interrupted by the user (Ctrl-C) or a cancel check */
  PRS_EFAULT,       /* the machine stopped for a fault (drive fault, lost node, limit) */
  PRS_EUNSTABLE     /* a configuration is statically unstable (negative stiffness eigenvalue) */
} prs_status;

typedef enum {
  PRS_DOM_NONE = 0,
  PRS_DOM_CORE, /* src/core: the model */
  PRS_DOM_SIM,  /* src/sim: actuators, profiles, checks, logs */
  PRS_DOM_CAN,  /* src/can: transports, CANopen */
  PRS_DOM_RIG,  /* src/rig: the machine */
  PRS_DOM_IO    /* files */
} prs_domain;

#define PRS_ERROR_MSG 1024

typedef struct {
  prs_status code;
  prs_domain domain;
  uint32_t detail; /* SDO abort code (PRS_EABORT), errno (PRS_EIO), else 0 */
  char msg[PRS_ERROR_MSG];
} prs_error;

/* Set err (may be NULL) to code in domain with a printf message; returns code. */
prs_status prs_error_set(prs_error *err, prs_domain dom, prs_status code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* The core's shorthand: prs_error_set(err, PRS_DOM_CORE, code, ...). */
prs_status prs_fail(prs_error *err, prs_status code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Prepend context to err->msg ("axis 2: " + msg), keeping code, domain and
 * detail. Returns err->code. err may be NULL. */
prs_status prs_error_wrap(prs_error *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The stable machine-readable word of a code: "invalid", "unreachable",
 * "noconv", "singular", "nomem", "limit", "io", "nodev", "again",
 * "timeout", "abort", "proto", "state", "busoff", "interrupted", "fault",
 * "unstable". */
const char *prs_status_name(prs_status code);
const char *prs_domain_name(prs_domain dom);
void prs_error_clear(prs_error *err);

#ifdef __cplusplus
}
#endif
#endif
