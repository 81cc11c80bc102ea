"""The sections of ``make bench`` (bench/run.py registers them by name).

Each section is a function ``section(out, ...)`` that appends its markdown
(tables from ``common.table`` and notes) to ``out``:

- timing.py: ``reference`` (time per MPC step, compiled against rebuilt) and ``scaling``;
- throughput.py: ``throughput`` (`uavsec run` sweeps, 1 and 2 workers);
- methods.py: ``methods`` (SDP against vector SCA) and ``unseen`` (random scenarios);
- memory.py: ``bcd`` (BCD against bcd.slots) and ``memory`` (peak memory per method);
- fixedcost.py: ``fixedcost`` (imports, compilation, whole runs; ``--before`` revisions).

bench/arrival.py, bench/robust.py, bench/robust_heldout.py and bench/fading_heldout.py are
sections in files of their own beside run.py (all but robust also run alone,
with bench/ as their directory, so ``from common import ...`` works there too).
"""
