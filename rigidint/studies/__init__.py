"""Studies built on the model: report, process zone, instants, sweep, bench, stress."""
