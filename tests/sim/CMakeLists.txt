# Tests for sim/.
