# libtwr: build the static library (double and float) and run its tests against the
# shared vectors (tests/vectors), under AddressSanitizer and UndefinedBehaviorSanitizer too.
#
#   make            libraries in build/
#   make test       double, float and sanitizer builds of the tests, run on the vectors
#
# The tolerances come from tests/tolerances.py (one file for every test of the project).
CC      ?= cc
PYTHON  ?= python3
BUILD   := build
WARN    := -std=c99 -Wall -Wextra -Werror -pedantic
# No fused multiply-add: the operation order of the Python reference.
OPT     := -O2 -ffp-contract=off -fno-trapping-math
CFLAGS  ?=
include sources.mk
SRCS    := $(addprefix src/,$(TWR_CORE_SRCS) $(TWR_THREAD_SRCS))
HDRS    := include/twr/twr.h include/twr/twr_reaction.h include/twr/twr_sensed.h $(addprefix src/,$(TWR_INTERNAL_HDRS)) sources.mk
VECTORS := ../tests/vectors
TOLS    := ../tests/tolerances.py
tol      = $(shell sed -n 's/^$(1) *= *\([^ #]*\).*/\1/p' $(TOLS))
SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g
# Division by zero in floating point is undefined in ISO C; trap it where the compiler can.
SAN     += $(shell echo 'int main(void){return 0;}' | $(CC) -fsanitize=float-divide-by-zero -x c - -o /dev/null 2>/dev/null && echo -fsanitize=float-divide-by-zero)

.PHONY: all test test-double test-float test-sanitize clean

all: $(BUILD)/libtwr.a $(BUILD)/libtwr_float.a

$(BUILD):
	mkdir -p $@

$(BUILD)/libtwr.a: $(SRCS) $(HDRS) | $(BUILD)
	rm -f $@ && for s in $(SRCS); do \
	  $(CC) $(WARN) $(OPT) $(CFLAGS) -Iinclude -c $$s -o $(BUILD)/$$(basename $$s .c).o || exit 1; \
	  ar rcs $@ $(BUILD)/$$(basename $$s .c).o; done

$(BUILD)/libtwr_float.a: $(SRCS) $(HDRS) | $(BUILD)
	rm -f $@ && for s in $(SRCS); do \
	  $(CC) $(WARN) $(OPT) $(CFLAGS) -DTWR_USE_FLOAT -Iinclude -c $$s -o $(BUILD)/f_$$(basename $$s .c).o || exit 1; \
	  ar rcs $@ $(BUILD)/f_$$(basename $$s .c).o; done

$(BUILD)/test_double: tests/test_libtwr.c $(BUILD)/libtwr.a
	$(CC) $(WARN) $(OPT) -DTWR_EXPECT_BITS=64 -Iinclude $< $(BUILD)/libtwr.a -lm -lpthread -o $@

$(BUILD)/test_float: tests/test_libtwr.c $(BUILD)/libtwr_float.a
	$(CC) $(WARN) $(OPT) -DTWR_USE_FLOAT -DTWR_EXPECT_BITS=32 -Iinclude $< $(BUILD)/libtwr_float.a -lm -lpthread -o $@

$(BUILD)/test_sanitize: tests/test_libtwr.c $(SRCS) $(HDRS) | $(BUILD)
	$(CC) $(WARN) -O1 -ffp-contract=off $(SAN) -DTWR_EXPECT_BITS=64 -DTWR_TEST_NAME='"sanitized"' -Iinclude tests/test_libtwr.c $(SRCS) -lm -lpthread -o $@

test: test-double test-float test-sanitize

test-double: $(BUILD)/test_double
	./$< $(VECTORS) $(call tol,C_VS_PYTHON) 1e300 $(call tol,ROLLOUT_GROWTH) $(call tol,FAST_KERNEL)

test-float: $(BUILD)/test_float
	./$< $(VECTORS) $(call tol,FLOAT_BUILD) $(call tol,FLOAT_BUILD_MAX_COND) 1 1 $(call tol,FLOAT_SINCOS)

# The sanitizer runtime may be missing (libasan/libubsan): skip with the install command,
# except under CI (CI=true), where a skip is a failure.
test-sanitize:
	@if echo 'int main(void){return 0;}' | $(CC) $(SAN) -x c - -o $(BUILD)/.san_probe 2>/dev/null; then \
	  $(MAKE) --no-print-directory $(BUILD)/test_sanitize && \
	  ./$(BUILD)/test_sanitize $(VECTORS) $(call tol,C_VS_PYTHON) 1e300 $(call tol,ROLLOUT_GROWTH) $(call tol,FAST_KERNEL); \
	elif [ "$$CI" = "true" ]; then \
	  echo "FAIL: the sanitizer runtime is missing (apt-get install gcc) and CI=true"; exit 1; \
	else \
	  echo "SKIP sanitizers: no ASan/UBSan runtime for $(CC) (install: apt-get install gcc)"; \
	fi

clean:
	rm -rf $(BUILD)
