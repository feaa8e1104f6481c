// Nothing but comments.
/* still nothing */
