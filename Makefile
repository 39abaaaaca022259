.PHONY: setup test demo clean distclean

# Debian packages, .venv, the editable install, the compiled libraries (idempotent).
setup:
	bash tools/setup.sh

test: setup
	.venv/bin/python -m pytest -q tests

demo: setup
	.venv/bin/python examples/demo.py

# Build outputs and caches (keeps .venv and the libraries in $$PYOMO_CONFIG_DIR/lib).
clean:
	rm -rf build dist .pytest_cache
	find . -path ./.venv -prune -o -name "*.egg-info" -prune -exec rm -rf {} + -o -name __pycache__ -prune -exec rm -rf {} +

# clean, and remove the virtual environment too.
distclean: clean
	rm -rf .venv
