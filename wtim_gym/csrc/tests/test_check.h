/* test_check.h -- the C tests' checks: CHECK(cond, printf-style message) counts every check in
 * g_checks and every failure in g_fail, printing the first TEST_CHECK_PRINTS failures (define it
 * before the include; default 60). The exit code of a test is its number of failures, capped. */
#ifndef WTIM_TEST_CHECK_H_
#define WTIM_TEST_CHECK_H_

#include <stdio.h>

#ifndef TEST_CHECK_PRINTS
#define TEST_CHECK_PRINTS 60
#endif

static int g_fail = 0;
static int g_checks = 0;

#define CHECK(cond, ...)                                                         \
  do {                                                                           \
    ++g_checks;                                                                  \
    if (!(cond)) {                                                               \
      ++g_fail;                                                                  \
      if (g_fail <= TEST_CHECK_PRINTS) {                                         \
        printf("FAIL %s:%d: ", __FILE__, __LINE__);                              \
        printf(__VA_ARGS__);                                                     \
        printf("\n");                                                            \
      }                                                                          \
    }                                                                            \
  } while (0)

#endif /* WTIM_TEST_CHECK_H_ */
