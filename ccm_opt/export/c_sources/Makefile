# Makefile of the ccm library, written by ccm_opt @VERSION@.
# `make` builds the static library libccm.a; `make shared` builds libccm.so.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror
# no fused multiply-add: the library rounds as ccm_opt's CasADi functions do
CFLAGS += -ffp-contract=off
LDLIBS = -lm
SOURCES = @SOURCES@
OBJECTS = $(SOURCES:.c=.o)

all: libccm.a

libccm.a: $(OBJECTS)
	$(AR) rcs $@ $(OBJECTS)

shared: libccm.so

libccm.so: $(SOURCES) ccm.h ccm_generated.h
	$(CC) $(CFLAGS) -fPIC -shared -o $@ $(SOURCES) $(LDLIBS)

%.o: %.c ccm.h ccm_generated.h
	$(CC) $(CFLAGS) -c -o $@ $<

clean:
	rm -f $(OBJECTS) libccm.a libccm.so

.PHONY: all shared clean
