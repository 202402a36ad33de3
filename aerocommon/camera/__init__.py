"""The camera both ends agree on: optics and mount (`config`) and the stream's wire format (`wire`)."""
