# Tests for model/.
