"""The .nl format: layout, writer, reader, evaluator, names and the operator table."""
