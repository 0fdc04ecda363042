# Controllers from a folder of problem files, rebuilt when (and only when) what they are made
# from changes: each `impactc build` writes a dependency file listing the problem file and the
# model files it reads, and make includes them. An unchanged problem is up to date in well
# under a second (impactc compares the inputs' hash with the folder's manifest).
#
#   make -j2                      check, then build every problems/*.yaml into build/<name>/
#   make check                    check only, as CI annotations: make check FORMAT=github
#   make run                      the hello world of every controller
#
# PROBLEMS, BUILD, IMPACTC and IMPACTC_FLAGS (flags of every build, such as --solver
# impactc_sqp or --native) can be set on the command line.

IMPACTC  ?= impactc
IMPACTC_FLAGS ?=
PROBLEMS ?= $(wildcard problems/*.yaml)
BUILD    ?= build
FORMAT   ?= text
NAMES    := $(basename $(notdir $(PROBLEMS)))
TARGETS  := $(NAMES:%=$(BUILD)/%/manifest.json)

.PHONY: all check run clean
all: $(TARGETS)

check:
	$(IMPACTC) check --format $(FORMAT) $(PROBLEMS)

# the folder's manifest stands for the folder: impactc writes it last
$(BUILD)/%/manifest.json: problems/%.yaml
	$(IMPACTC) build $(IMPACTC_FLAGS) $< -o $(BUILD)/$* --depfile $(BUILD)/$*.d

run: $(TARGETS)
	for name in $(NAMES); do ./$(BUILD)/$$name/hello_world_$$name || exit 1; done

clean:
	rm -rf $(BUILD)

-include $(NAMES:%=$(BUILD)/%.d)
