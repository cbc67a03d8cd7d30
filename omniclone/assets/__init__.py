"""Files shipped inside the package: the default tracker policy (tracker/student.onnx)."""
