"""Drawing and pictures. Heavy libraries (matplotlib, imageio) are imported only where used."""
