/* error.c — the one error type (prs_error.h): setting, wrapping, naming. */
#include "prs_error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static prs_status vset(prs_error *err, prs_domain dom, prs_status code, const char *fmt, va_list ap) {
  if (err) {
    err->code = code;
    err->domain = dom;
    err->detail = 0;
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
  }
  return code;
}

prs_status prs_error_set(prs_error *err, prs_domain dom, prs_status code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vset(err, dom, code, fmt, ap);
  va_end(ap);
  return code;
}

prs_status prs_fail(prs_error *err, prs_status code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vset(err, PRS_DOM_CORE, code, fmt, ap);
  va_end(ap);
  return code;
}

prs_status prs_error_wrap(prs_error *err, const char *fmt, ...) {
  if (!err) return PRS_EINVAL;
  char head[PRS_ERROR_MSG];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(head, sizeof head, fmt, ap);
  va_end(ap);
  size_t h = strlen(head), t = strnlen(err->msg, sizeof err->msg - 1);
  if (h > sizeof err->msg - 1) h = sizeof err->msg - 1;
  if (h + t > sizeof err->msg - 1) t = sizeof err->msg - 1 - h; /* the tail is cut, never the context */
  memmove(err->msg + h, err->msg, t);
  memcpy(err->msg, head, h);
  err->msg[h + t] = 0;
  if (err->code == PRS_OK) err->code = PRS_EINVAL; /* wrapping a non-error is a bug upstream; never report OK */
  return err->code;
}

const char *prs_status_name(prs_status code) {
  switch (code) {
  case PRS_OK: return "ok";
  case PRS_EINVAL: return "invalid";
  case PRS_EUNREACHABLE: return "unreachable";
  case PRS_ENOCONV: return "noconv";
  case PRS_ESINGULAR: return "singular";
  case PRS_ENOMEM: return "nomem";
  case PRS_ELIMIT: return "limit";
  case PRS_EIO: return "io";
  case PRS_ENODEV: return "nodev";
  case PRS_EAGAIN: return "again";
  case PRS_ETIMEOUT: return "timeout";
  case PRS_EABORT: return "abort";
  case PRS_EPROTO: return "proto";
  case PRS_ESTATE: return "state";
  case PRS_EBUSOFF: return "busoff";
  case PRS_EINTR: return "interrupted";
  case PRS_EFAULT: return "fault";
  case PRS_EUNSTABLE: return "unstable";
  }
  return "unknown";
}

const char *prs_domain_name(prs_domain dom) {
  switch (dom) {
  case PRS_DOM_NONE: return "";
  case PRS_DOM_CORE: return "core";
  case PRS_DOM_SIM: return "sim";
  case PRS_DOM_CAN: return "can";
  case PRS_DOM_RIG: return "rig";
  case PRS_DOM_IO: return "io";
  }
  return "";
}

void prs_error_clear(prs_error *err) {
  if (err) {
    err->code = PRS_OK;
    err->domain = PRS_DOM_NONE;
    err->detail = 0;
    err->msg[0] = 0;
  }
}
