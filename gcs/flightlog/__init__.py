"""Flight log: the signal table (signals.csv), the summary JSON and the plots (tlog: gcs.link)."""

from gcs.flightlog.signals import COLUMNS, SignalWriter, read_signals
from gcs.flightlog.summary import SUMMARY_KEYS, RunStats, make_summary, write_summary

__all__ = ["COLUMNS", "SUMMARY_KEYS", "RunStats", "SignalWriter", "make_summary", "read_signals", "write_summary"]
