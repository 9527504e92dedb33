/* wtim_format_error.h -- shared by the CPython bindings: raise an exception with a
 * printf-formatted message.  PyErr_Format knows no %g (it printed "%g" and misread the
 * arguments after it), so the bindings' messages with floats are formatted here. */
#ifndef WTIM_FORMAT_ERROR_H_
#define WTIM_FORMAT_ERROR_H_

#include <Python.h>
#include <stdarg.h>
#include <stdio.h>

/* Set `type` with the message printf(fmt, ...) (at most 511 characters); returns NULL. */
static PyObject* format_error(PyObject* type, const char* fmt, ...) {
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  PyErr_SetString(type, msg);
  return NULL;
}

#endif /* WTIM_FORMAT_ERROR_H_ */
