# Build the example against one generated table:
#   python -m pspb_codegen build --target c --out pspb/
#   make TABLE=656_1 PSPB_DIR=pspb
TABLE ?= 656_1
PSPB_DIR ?= ../../generated/c
CC ?= cc
CFLAGS ?= -std=c99 -Wall -Wextra -Werror -pedantic -O2

example: main.c $(PSPB_DIR)/pspb_$(TABLE).c $(PSPB_DIR)/pspb_$(TABLE).h
	$(CC) $(CFLAGS) -I$(PSPB_DIR) \
	  -DPSPB_HEADER='"pspb_$(TABLE).h"' \
	  -DPSPB_COEFFICIENTS=pspb_$(TABLE)_coefficients \
	  -DPSPB_EVALUATE=pspb_$(TABLE)_evaluate \
	  -o $@ main.c $(PSPB_DIR)/pspb_$(TABLE).c

clean:
	rm -f example

.PHONY: clean
