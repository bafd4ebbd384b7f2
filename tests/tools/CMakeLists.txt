# Tests for tools/.
