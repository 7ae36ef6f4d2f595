/* stderr into a temporary file while the code under test runs, for the
 * tests that check a program's messages word for word. */
#ifndef DC_TEST_CAPTURE_STDERR_H
#define DC_TEST_CAPTURE_STDERR_H

#include "tests/c/test_util.h"

#include <unistd.h>

static int saved_stderr = -1;
static FILE *captured;

static void capture_stderr(void)
{
    fflush(stderr);
    captured = tmpfile();
    assert_non_null(captured);
    saved_stderr = dup(2);
    assert_true(saved_stderr >= 0);
    assert_true(dup2(fileno(captured), 2) >= 0);
}

/* Ends the capture and returns what was written (valid until the next call). */
static const char *captured_stderr(void)
{
    static char text[2048];
    fflush(stderr);
    dup2(saved_stderr, 2);
    close(saved_stderr);
    rewind(captured);
    size_t n = fread(text, 1, sizeof text - 1, captured);
    text[n] = '\0';
    fclose(captured);
    return text;
}

#endif
