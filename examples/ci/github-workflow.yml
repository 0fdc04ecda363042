# A GitHub Actions job for a repository of problem files laid out as this folder expects
# (problems/*.yaml, this Makefile): copy it to .github/workflows/controllers.yml.
# The check's diagnostics become annotations on the pull request (--format github); the
# controllers are built with the Makefile and their hello worlds run.
name: controllers
on: [push, pull_request]
jobs:
  controllers:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with: {python-version: "3.11"}
      - run: python -m pip install impactc   # or from wherever you keep impactc
      - name: check
        run: make check FORMAT=github
      - name: build
        run: make -j2
      - name: run the hello worlds
        run: make run
